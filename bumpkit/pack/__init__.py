"""Packing glTF assets for delivery: KTX2 textures with normal-aware mips, quantised and
meshopt-compressed geometry (:mod:`bumpkit.pack.options`)."""
