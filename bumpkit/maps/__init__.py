"""Pure array operations on images: height -> normal maps, integration, 3x3 filters,
colour conversions and the course's procedural patterns.
"""
