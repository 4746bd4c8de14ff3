"""Geometry: domain shapes as curves and inside tests, 2D and 3D meshing, outlines and masks.

Holds: plane curves and point-in-polygon tests (:mod:`~femfib.geometry.curves`), gmsh sessions and
the OCC geometry of a domain (:mod:`~femfib.geometry.occ`), triangle meshes
(:mod:`~femfib.geometry.mesh`), tetrahedral meshes (:mod:`~femfib.geometry.mesh3d`), the outline
as a curve and fibers along it (:mod:`~femfib.geometry.outline`), microscopy masks
(:mod:`~femfib.geometry.mask`), fibers traced in actin images (:mod:`~femfib.geometry.trace`) and
:func:`resolve_scene` (:mod:`~femfib.geometry.resolve`).

May import: :mod:`femfib.scene`.
"""

from femfib.geometry.resolve import resolve_scene

__all__ = ["resolve_scene"]
