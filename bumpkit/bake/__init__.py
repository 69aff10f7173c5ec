"""Baking: maps written into a mesh's UV atlas (procedural patterns).
"""
