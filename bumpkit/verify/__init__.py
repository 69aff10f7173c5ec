"""Verification: measured proof that a normal map and its tangent frames are right.
"""
