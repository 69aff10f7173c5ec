"""Names vulture reports as unused that are used: read by a library or framework, called
through a protocol, or public API of a documented module.

Read by vulture only (``python -m vulture bumpkit tests tools tools/vulture_whitelist.py``,
tests/test_lint.py); never imported or run. Each entry says who uses the name. Dead code
is deleted, not listed here.
"""

import argparse
import warnings

import bpy
import moderngl
import pygltflib
import conftest
import test_review
import test_review_browser
import test_batch_dask
import test_install
import test_mikktspace
import test_verify
import trimesh.resolvers
import xatlas

import bumpkit
import bumpkit.mesh.unwrap
from bumpkit.io import imageheader, uris
from bumpkit.maps import colour, integrability
from bumpkit.mesh.tangents import mikktspace, primitive
from bumpkit.render import materials

# --------------------------------------------------------------------------- Python and argparse
bumpkit.__getattr__  # PEP 562: the lazy public names of `import bumpkit`
bumpkit.__dir__  # PEP 562: dir(bumpkit) lists the lazy public names
bumpkit.mesh.unwrap.__class__  # set to _CallableModule so `bumpkit.mesh.unwrap(...)` stays callable
argparse.ArgumentParser._negative_number_matcher  # argparse reads it (cli: "-1,0,0" is a value)
warnings.showwarning  # the warnings module calls it (cli and cli/runtime: one-line warnings)

# --------------------------------------------------------------------------- library protocols
trimesh.resolvers.Resolver.namespaced  # abstract method of trimesh's Resolver (uris.PolicyResolver)
uris.namespace  # the parameter of that abstract method's signature
pygltflib.Asset.generator  # written to the glTF's asset.generator (gltf_write)
xatlas.PackOptions.bilinear  # xatlas reads its pack options (mesh/unwrap)
mikktspace.MikkFrames.degenerate  # passed to the C extension by name through _asdict(), which fills it

# --------------------------------------------------------------------------- moderngl reads these
moderngl.Context.cull_face  # render/cel, render/frame
moderngl.Context.blend_func  # render/cel, render/surface
moderngl.Context.patch_vertices  # render/gpumesh: tessellation patches of 3 vertices
moderngl.Framebuffer.depth_mask  # render/surface: transparent surfaces do not write depth
moderngl.Texture.repeat_x  # render/cel, render/textures
moderngl.Texture.repeat_y  # render/cel, render/textures

# --------------------------------------------------------------------------- Blender reads these
# (tools/bench_bake_blender.py sets up a Cycles bake through bpy)
bpy.types.RenderSettings.engine
bpy.types.RenderSettings.threads_mode
bpy.types.Material.use_nodes
bpy.types.Nodes.active
bpy.types.LayerObjects.active
bpy.types.BakeSettings.use_selected_to_active
bpy.types.BakeSettings.cage_extrusion
bpy.types.BakeSettings.max_ray_distance
bpy.types.BakeSettings.normal_space

# --------------------------------------------------------------------------- public records and data
imageheader.ImageHeader.sample_bytes  # a field of the parsed header (decoded_bytes is computed from it)
primitive.TangentStats.vertices_in  # a field of what the public primitive_tangents returns
materials.Material.alpha_map  # Material fields are set by keyword and read by name (UV_MAPS, MAP_DEFINES)
materials.Material.emissive_map  # as alpha_map
materials.Material.metallic_map  # as alpha_map
colour.HEAT_RAMP  # public data of bumpkit.maps.colour (README: Library), the ramp of heat()
integrability.VERDICTS  # the verdicts integrability.detect_convention returns, for callers to match on

# --------------------------------------------------------------------------- pytest reads these
test_batch_dask.pytestmark  # marks the module slow
test_install.pytestmark  # marks the module slow
test_review_browser.pytestmark  # marks the module slow
test_mikktspace._reference_is_installed  # autouse fixture: a missing reference fails the module
test_verify.gl_clean  # autouse fixture: no GL error before or after each test
conftest.pytest_collection_modifyitems  # a pytest hook: marks tests/slow_tests.txt's tests slow
test_review._Tags.handle_starttag  # html.parser.HTMLParser calls it
test_review._Tags.handle_data  # html.parser.HTMLParser calls it
test_review_browser._Quiet.log_message  # http.server.BaseHTTPRequestHandler calls it (quiet: no line per request)
