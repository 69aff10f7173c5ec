"""Defaults shared by the render/verify library and CLI (no imports: the CLI reads them cheaply)."""

DEFAULT_SIZE = (512, 512)
DEFAULT_MSAA = 4
DEFAULT_VIEW = "iso"
DEFAULT_LIGHT_DIR = (0.4, 0.6, 0.7)
DEFAULT_LIGHT_COLOR = (1.0, 1.0, 1.0)
# the default light rig, tied to the camera (directions in camera space: +x right, +y up,
# +z towards the viewer): a key light above right of the viewer, DEFAULT_LIGHT_DIR, and a
# diffuse fill from the lower left at a third of its strength, so every view shows the surface
DEFAULT_FILL_DIR = (-0.6, -0.25, 0.75)
DEFAULT_FILL_COLOR = (0.35, 0.35, 0.35)
DEFAULT_AMBIENT = (0.08, 0.08, 0.08)
DEFAULT_ALPHA_CUTOFF = 0.5  # glTF 2.0 material.alphaCutoff default
DEFAULT_BASE_COLOR = (0.8, 0.8, 0.8, 1.0)
DEFAULT_GLOSS = 0.5
DEFAULT_SPECULAR = 0.5
ALPHA_MODES = ("opaque", "mask", "blend")
NAMED_VIEWS = ("front", "back", "right", "left", "top", "bottom", "iso")
#: largest render width/height accepted (keeps a typo like --size 100000 from exhausting memory)
MAX_TARGET_SIZE = 16384

# verification (bumpkit.verify.height_check)
DEFAULT_VERIFY_VIEWS = 6
DEFAULT_VERIFY_SIZE = 512
DEFAULT_THRESHOLD_DEG = 5.0
