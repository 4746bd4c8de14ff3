"""A parsed scene made concrete: fibers along the outline get their points, mask outlines are traced.

:func:`femfib.scene.parse_scene` keeps a scene plain data; what needs the domain's geometry is done
here, so that the scene layer never calls the mesher. :func:`resolve_scene` is idempotent: a scene
whose fibers all have their points comes back as it is.
"""

from __future__ import annotations

import dataclasses

from femfib.geometry.mask import outline_points
from femfib.geometry.outline import boundary_fiber
from femfib.scene import Scene

__all__ = ["resolve_scene"]


def resolve_scene(scene: Scene) -> Scene:
    """The scene with every fiber along the outline resolved into points (and ``closed``).

    A mask domain (or a spread cell's mask footprint) is traced here, so that an unreadable or empty
    mask is a :class:`~femfib.scene.SceneError` before anything is computed. Errors name the key.
    """
    domain, mesh_size = scene.domain, scene.solver.mesh_size
    if domain.shape == "mask":
        outline_points(domain, mesh_size)
    if domain.footprint is not None and domain.footprint.shape == "mask":
        outline_points(domain.footprint, mesh_size)
    fibers = list(scene.fibers)
    for i, f in enumerate(fibers):
        if f.boundary is not None and not f.points:
            b = f.boundary
            pts, closed = boundary_fiber(
                domain, b.offset, b.start, b.end, mesh_size=mesh_size, key=f"fiber[{i}].boundary"
            )
            fibers[i] = dataclasses.replace(f, points=tuple(map(tuple, pts.tolist())), closed=closed)
    if fibers == list(scene.fibers):
        return scene
    return dataclasses.replace(scene, fibers=tuple(fibers))
