"""Write ``box_barge.stl``: the example hull of docs/hydrodynamics.md.

A box barge 120 m long, 32 m wide, 10 m deep, floating at a 6 m draft: its faces in
6 m x 5.33 m x 2 m quads, each split into two triangles, the hull closed above the
waterline (``floatover hydro make`` keeps what lies below z = 0). Needs capytaine and
meshio (``pip install 'floatover[bem]'``)::

    python examples/hulls/make_box_barge.py
"""

from pathlib import Path

import capytaine as cpt
import meshio
import numpy as np

box = cpt.mesh_parallelepiped(size=(120.0, 32.0, 10.0), resolution=(20, 6, 5), center=(0, 0, -1))
faces = np.asarray(box.faces)
triangles = np.vstack([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])
out = Path(__file__).with_name("box_barge.stl")
meshio.write(out, meshio.Mesh(box.vertices, [("triangle", triangles)]), binary=True)
print(f"wrote {out}: {len(triangles)} triangles")
