"""Files in and out: images, PNG, OBJ, glTF read and write, atomic outputs.

Every reader returns the data model of :mod:`bumpkit.mesh.model` or plain arrays;
nothing above this layer opens a file itself.
"""
