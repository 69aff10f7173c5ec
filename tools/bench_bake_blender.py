"""Blender's Cycles CPU bake of a tangent-space normal map, for tools/bench_bake.py.

Run with a Python that has the ``bpy`` wheel (tools-only, not a bumpkit dependency)::

    python tools/bench_bake_blender.py MESHES.npz OUT.npy SIZE SAMPLES EXTRUSION MAX_DISTANCE MARGIN THREADS \
        [TYPES [AO_SAMPLES]]

MESHES.npz holds low_positions/low_triangles/low_uvs/low_normals and high_positions/
high_triangles/high_normals (bumpkit's internal conventions: v-up UVs). Both meshes get
their normals as Blender custom normals, so Blender's MikkTSpace frame and the high-poly's
shading normals are the ones bumpkit uses. Prints one JSON line: the bake operator's wall
time (scene setup and the ``bpy`` import excluded) and the setup time; writes the baked
RGB (row 0 = top, like bumpkit) to OUT.npy.

TYPES (default NORMAL): comma-separated Cycles bake types baked one after the other into
their own images (e.g. NORMAL,AO,POSITION: the maps of bumpkit's full set Blender has),
AO at AO_SAMPLES samples (default 32), the others at SAMPLES; ``bake_s`` is their sum and
``bake_by_type`` each one's; OUT.npy holds the first type's map.
"""

import json
import sys
import time

import numpy as np


def make_object(bpy, name, positions, triangles, normals, uvs=None):
    me = bpy.data.meshes.new(name)
    n, m = len(positions), len(triangles)
    me.vertices.add(n)
    me.vertices.foreach_set("co", positions.astype(np.float32).ravel())
    me.loops.add(3 * m)
    me.loops.foreach_set("vertex_index", triangles.astype(np.int32).ravel())
    me.polygons.add(m)
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
    me.update()
    me.polygons.foreach_set("use_smooth", np.ones(m, bool))
    if uvs is not None:
        layer = me.uv_layers.new(name="UVMap")
        layer.data.foreach_set("uv", uvs[triangles.ravel()].astype(np.float32).ravel())
    me.normals_split_custom_set_from_vertices([tuple(v) for v in normals.astype(np.float64)])
    me.update()
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def main():
    meshes, out, size, samples, extrusion, distance, margin, threads = sys.argv[1:9]
    size, samples, margin, threads = int(size), int(samples), int(margin), int(threads)
    types = sys.argv[9].split(",") if len(sys.argv) > 9 else ["NORMAL"]
    ao_samples = int(sys.argv[10]) if len(sys.argv) > 10 else 32
    extrusion, distance = float(extrusion), float(distance)
    t0 = time.perf_counter()
    import bpy

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    data = np.load(meshes)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.render.threads_mode = "FIXED"
    scene.render.threads = threads
    low = make_object(bpy, "low", data["low_positions"], data["low_triangles"], data["low_normals"],
                      data["low_uvs"])
    high = make_object(bpy, "high", data["high_positions"], data["high_triangles"], data["high_normals"])
    images = {}
    material = bpy.data.materials.new("baked")
    material.use_nodes = True
    node = material.node_tree.nodes.new("ShaderNodeTexImage")
    for kind in types:
        images[kind] = bpy.data.images.new(f"baked_{kind}", size, size, float_buffer=True, alpha=False)
        images[kind].colorspace_settings.name = "Non-Color"
    material.node_tree.nodes.active = node
    low.data.materials.append(material)
    bpy.ops.object.select_all(action="DESELECT")
    high.select_set(True)
    low.select_set(True)
    bpy.context.view_layer.objects.active = low
    bake = scene.render.bake
    bake.use_selected_to_active = True
    bake.cage_extrusion = extrusion
    bake.max_ray_distance = distance
    bake.margin = margin
    bake.normal_space = "TANGENT"
    t_setup = time.perf_counter() - t0
    by_type = {}
    for kind in types:
        node.image = images[kind]
        scene.cycles.samples = ao_samples if kind == "AO" else samples
        t0 = time.perf_counter()
        bpy.ops.object.bake(type=kind, normal_space="TANGENT", use_selected_to_active=True,
                            cage_extrusion=extrusion, max_ray_distance=distance, margin=margin)
        by_type[kind] = time.perf_counter() - t0
    t_bake = sum(by_type.values())
    pixels = np.empty(size * size * 4, np.float32)
    images[types[0]].pixels.foreach_get(pixels)
    rgb = pixels.reshape(size, size, 4)[::-1, :, :3]  # Blender's row 0 is the bottom
    np.save(out, np.ascontiguousarray(rgb))
    print(json.dumps({"import_s": t_import, "setup_s": t_setup, "bake_s": t_bake, "bake_by_type": by_type,
                      "version": bpy.app.version_string}))


if __name__ == "__main__":
    main()
