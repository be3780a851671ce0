"""Write the shipped hemisphere's hull and lid as Gmsh files, a quarter each.

The panels are those ``floatover_fmu.data.make_databases`` solves ``hemisphere.nc`` on (a
sphere of radius 2 m, 80 x 80 panels, its immersed half; a disk of 20 x 80 panels at z = 0),
kept where x > 0 and y > 0: with the symmetry planes xOz and yOz declared they are the whole
hull again. ``floatover hydro make`` reproduces the shipped database from them::

    python examples/hulls/make_hemisphere.py
    floatover hydro make examples/hulls/hemisphere.msh --symmetry xOz,yOz \\
        --lid-mesh examples/hulls/hemisphere_lid.msh --omega 0.02:5.02:0.1 --out hemisphere.nc
"""

from pathlib import Path

import numpy as np


def _quarter(mesh):
    """The vertices and quads of ``mesh`` (a capytaine mesh) whose centres lie at x > 0,
    y > 0, the vertices renumbered."""
    mesh = mesh.merged()
    centres = mesh.faces_centers
    faces = mesh.faces[(centres[:, 0] > 0) & (centres[:, 1] > 0)]
    used, faces = np.unique(faces, return_inverse=True)
    return mesh.vertices[used], faces.reshape(-1, 4)


HERE = Path(__file__).resolve().parent


def main(out=HERE):
    import capytaine as cpt
    import meshio

    sphere = cpt.mesh_sphere(radius=2.0, resolution=(80, 80), axial_symmetry=True)
    hull = sphere.immersed_part()
    lid = cpt.mesh_disk(radius=2.0, resolution=(20, 80), normal=(0, 0, 1), axial_symmetry=True)
    for name, mesh in (("hemisphere", hull), ("hemisphere_lid", lid)):
        vertices, quads = _quarter(mesh)
        path = Path(out) / f"{name}.msh"
        tags = [np.ones(len(quads), int)]
        cells = meshio.Mesh(
            vertices,
            [("quad", quads)],
            cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags},
        )
        meshio.write(path, cells, file_format="gmsh22", binary=False)
        print(f"wrote {path}: {len(quads)} panels")


if __name__ == "__main__":
    main()
