"""Meshes as arrays: the shared data model, geometry, welding, UV unwrapping and
tangent frames.
"""
