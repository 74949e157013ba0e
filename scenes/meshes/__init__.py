"""Procedural low-poly meshes of indoor objects, parametric in their extents.

Every category in :data:`BUILDERS` turns a bounding-box size and two colours into an
:class:`ObjectModel`: a vertex-coloured :class:`trimesh.Trimesh` that looks like the thing,
plus the horizontal :class:`Surface` rectangles other objects may stand on.  Surfaces agree
exactly with the geometry: an item standing 1 mm above a surface, with its footprint inside
the rect and no taller than the clearance, does not touch the mesh (the placement code checks
this with exact mesh-mesh collision).

Object frame: origin at the centre of the bounding box, x = width, y = depth, z up.  The
front of an object (the side a person uses: sofa seat, fridge doors, screen, oven door) faces
+y; wall-standing objects have their back (-y) against the wall.  Mesh bounds are exactly
``[-extents/2, +extents/2]``.

Builders lay parts out with the floor at z = 0 and x/y centred on the origin, touching all six
faces of the box.  A final per-axis affine fit (`primitives._assemble`) maps the parts' bounds onto
the requested box: it is the identity up to round-off for boxy furniture and absorbs the
approximation of round parts (spheres, tori) elsewhere.  Surfaces go through the same map, so
they stay exact.  Nothing here is random: equal inputs give identical arrays.

The package's modules: `primitives` (the records, the parts and their fit onto the box), the
builders by kind (`furniture`, `appliances`, `small`, `vehicles`, `decor`), and `registry`
(`BUILDERS`, the explicit registry, and `build_object`).
"""

from scenes.meshes.primitives import RGB, Builder, Built, ObjectModel, Part, Surface
from scenes.meshes.registry import BUILDERS, CATEGORIES, build_object

__all__ = ["Surface", "ObjectModel", "build_object", "BUILDERS", "CATEGORIES", "RGB", "Part", "Built", "Builder"]
