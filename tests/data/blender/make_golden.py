"""Scratch script (run with Blender's bpy, outside the test suite) that made lattice.blend and
blender_lattice.json: python make_golden.py OUT_DIR."""

import json
import sys

import bpy
import numpy as np
from mathutils import Euler, Vector

out = sys.argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
lat = bpy.data.lattices.new("FFD")
lat.points_u, lat.points_v, lat.points_w = 4, 3, 2
lat.interpolation_type_u = "KEY_BSPLINE"
lat.interpolation_type_v = "KEY_CATMULL_ROM"
lat.interpolation_type_w = "KEY_CARDINAL"
ob = bpy.data.objects.new("FFD", lat)
scene.collection.objects.link(ob)
ob.location = (0.3, -0.2, 0.1)
ob.rotation_euler = Euler((0.2, -0.1, 0.4), "XYZ")
ob.scale = (2.0, 1.0, 0.5)
rng = np.random.default_rng(0)
for p in lat.points:
    p.co_deform = Vector(p.co) + Vector(rng.normal(scale=0.08, size=3).tolist())
# a point cloud mesh, mostly inside the lattice, some outside (extrapolated)
local = rng.uniform(-0.65, 0.65, size=(60, 3))
M = np.array(ob.matrix_world)
world = local @ M[:3, :3].T + M[:3, 3]
me = bpy.data.meshes.new("cloud")
me.from_pydata(world.tolist(), [], [])
cloud = bpy.data.objects.new("cloud", me)
scene.collection.objects.link(cloud)
mod = cloud.modifiers.new("lattice", "LATTICE")
mod.object = ob
bpy.context.view_layer.update()
dg = bpy.context.evaluated_depsgraph_get()
ev = cloud.evaluated_get(dg)
deformed = np.array([tuple(v.co) for v in ev.data.vertices])
bpy.ops.wm.save_as_mainfile(filepath=out + "/lattice.blend", compress=True)
desc = {
    "blender": bpy.app.version_string,
    "points_uvw": [lat.points_u, lat.points_v, lat.points_w],
    "interpolation": [lat.interpolation_type_u, lat.interpolation_type_v, lat.interpolation_type_w],
    "matrix_world": [list(r) for r in ob.matrix_world],
    "co": [tuple(p.co) for p in lat.points],
    "co_deform": [tuple(p.co_deform) for p in lat.points],
    "mesh_rest": world.tolist(),
    "mesh_deformed": deformed.tolist(),
}
with open(out + "/blender_lattice.json", "w") as fh:
    json.dump(desc, fh, indent=1)
print("ok", deformed.shape, np.abs(deformed - world).max())
