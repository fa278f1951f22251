"""``cpo design``: the camera designer in the browser, a view of :class:`Design`.

A local web app served on 127.0.0.1 by viser (its prebuilt three.js client is in the wheel:
nothing is loaded from the internet). The vehicle in 3-D, the control points coloured by
how many cameras see them (grey 0, green 1, blue 2+), every camera as a small numbered
frustum (the selected one orange, locked ones dark) and the selected camera's field of view
to its real range (every camera's with "all view ranges"); orbit and zoom with the mouse.

* Click the vehicle to add a camera at the nearest candidate mount; drag the selected
  camera's gizmo to move it along the surface (it snaps to the nearest mount on release);
  turn it with the yaw and pitch sliders (physical instances: continuous angles in the
  mount's range) or a turn in degrees about one of the grid's two axes (thesis instances:
  the rotation cross's yaw or pitch, in its steps; the heading and angle down shown beside); delete or lock it.
* The summary pinned on top: coverage % and cameras, and after an optimization its bound
  and the design's gap to it; points seen 0 / 1 / 2+ times, the k-coverage value (f(1) = 1,
  f(2) = 1.5) and the update's time in the closed Details folder.
* "optimize: the rest" keeps the locked cameras and lets a method (swap local search, the
  exact MIP warm-started from the design, or the certified continuous refinement) fill or
  improve the others, with progress and "stop"; "all" frees every camera.
* Undo and redo; save the design as a verified Result JSON (``cpo solve --start`` and
  ``cpo design --result`` open it), load one, write the picture of ``cpo show``.

The package: the editable design (:mod:`.design`, :mod:`.poses`, :mod:`.optimize`; no
browser needed), the web app (:mod:`.app`) with its scene (:mod:`.scene`), panel
(:mod:`.panel`) and server guard (:mod:`.server`).
"""

from __future__ import annotations

from cpo.solvers.starts import nearest_pose, start_poses

from .app import Designer, run
from .design import Design
from .poses import DesignCamera
from .scene import display_mesh

__all__ = ["Design", "DesignCamera", "Designer", "display_mesh", "nearest_pose", "run", "start_poses"]
