"""Headless OpenGL rendering for verifying normal maps, tangents and special maps.

Importing this package is cheap: moderngl is imported by the modules that use
it, and no GL context exists until :func:`bumpkit.render.context.get_context`
is called.

Modules
-------
context    the one cached standalone EGL context
shaders    ``.glsl`` package data -> moderngl programs
gpumesh    vertex/index buffers for a triangle mesh, one VAO per program
targets    offscreen framebuffers (8-bit, 16-bit, float; MSAA) and read-back
textures   numpy images -> GL textures (row 0 = top, sampled with v-up UVs)
camera     view/projection matrices and named views
materials  which special maps a draw uses (flags or glTF material)
surface    the surface pass: bump/normal, light, gloss, alpha, emissive maps
displace   the displacement pass (tessellation shaders)
pipeline   mesh + material + views -> images (what ``bumpkit render`` calls)
prepare    a loaded primitive -> the vertex data its material needs (with notices)
gltfmaterial  a glTF material -> Material (maps decoded)
contact    the verification contact sheet
defaults   constants shared by the library and the CLI

Passes of the course's other techniques (cel shading, outlines, post filters,
procedural patterns) live in ``cel``, ``post`` and ``procedural`` and plug into
``pipeline``'s registries.
"""
