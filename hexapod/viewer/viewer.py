"""The browser viewer: the machine at a pose, the reference ghost, the TCP uncertainty.

Scene (meshcat paths under ``hexapod/``, shifted so the camera orbits the
machine's middle):

- ``machine``: the URDF visual model, legs placed by ``Hexapod.configuration``;
  strut bodies coloured by :meth:`Viewer.set_strut_values`.
- ``reference``: a translucent violet copy of the machine at the reference
  pose, and ``reference_tcp``, a violet dot at the reference TCP with the
  estimation error magnified by the ellipsoid's scale, so dot and ellipsoid
  compare directly.
- ``uncertainty/ellipsoid``: the ``n_sigma`` TCP position ellipsoid (green),
  ``uncertainty/cone``: the tool-axis tilt cone (teal), both magnified and
  labelled with their scale.
- ``labels``: the scale legend, the strut colour key and, after an unreachable
  pose, a notice on a red panel.

A pose that leaves the workspace (stroke or joint cone) is not drawn: the
viewer keeps the last good pose, says so in the scene and in
:attr:`Viewer.status`, and warns; it never raises for it.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path
from types import TracebackType

import meshcat
import numpy as np
import pinocchio as pin
import zmq
from pinocchio.visualize import MeshcatVisualizer

from estimation.errors import DataError
from hexapod.model import Hexapod
from hexapod.viewer import scene, shapes
from hexapod.viewer.server import LOOPBACK_HOST, MeshcatServer, ViewerError
from kinematics import as_xyzquat, check_reachable, rt_to_xyzquat, xyzquat_to_rt
from kinematics.errors import KinematicsError

__all__ = ["UnreachablePoseWarning", "Viewer"]

_ROOT = "hexapod"
_REPLY_TIMEOUT_MS = 15000
_GHOST_OPACITY = 0.3


class UnreachablePoseWarning(UserWarning):
    """A pose asked of the viewer is outside the workspace; the last good pose stays."""


def _tcp_to_platform(poses: np.ndarray, T_platform_tcp: pin.SE3) -> np.ndarray:
    R, p = xyzquat_to_rt(poses)
    R_p = R @ T_platform_tcp.rotation.T
    return rt_to_xyzquat(R_p, p - R_p @ T_platform_tcp.translation)


class Viewer:
    """meshcat viewer of a hexapod, served on 127.0.0.1 unless told otherwise.

    Parameters
    ----------
    hexapod
        The machine; default :meth:`Hexapod.default`.
    server
        A running (or startable) :class:`MeshcatServer` to use; the viewer
        then leaves it running on :meth:`close`. Default: start its own with
        ``host``, ``port`` and ``allow_remote``, and stop it on close.
    camera
        Where the camera looks from.
    """

    def __init__(
        self,
        hexapod: Hexapod | None = None,
        *,
        server: MeshcatServer | None = None,
        host: str = LOOPBACK_HOST,
        port: int | None = None,
        allow_remote: bool = False,
        camera: scene.CameraView | None = None,
    ) -> None:
        self.hexapod = hexapod if hexapod is not None else Hexapod.default()
        self.camera = camera if camera is not None else scene.CameraView()
        self._owns_server = server is None
        self.server = server if server is not None else MeshcatServer(
            host, port, allow_remote=allow_remote)
        #: Last message about the displayed pose ("" while all is well).
        self.status = ""
        self._pose: np.ndarray | None = None
        # (q, T_base_platform XYZQUAT) of what the machine and ghost show.
        self._good: tuple[np.ndarray, np.ndarray] | None = None
        self._reference: tuple[np.ndarray, np.ndarray] | None = None
        self._shapes: tuple[scene.UncertaintyShape, scene.UncertaintyShape] | None = None
        self._frame: tuple[np.ndarray, np.ndarray] | None = None
        try:
            self.server.start()
            self._vis = self.server.connect(reply_timeout_s=_REPLY_TIMEOUT_MS / 1000)
            self._machine = self._load_model("machine")
            self._ghost = self._load_model("reference", ghost=True)
            self._setup_scene()
            self.show(self.hexapod.geometry.home_pose, of="platform")
        except BaseException:
            self.close()
            raise

    # -- set-up -------------------------------------------------------------
    def _load_model(self, name: str, *, ghost: bool = False) -> MeshcatVisualizer:
        viz = MeshcatVisualizer(self.hexapod.model, self.hexapod.collision_model,
                                self.hexapod.visual_model)
        viz.initViewer(viewer=self._vis)
        rgba = [*scene.GHOST_RGB, _GHOST_OPACITY] if ghost else None
        viz.loadViewerModel(rootNodeName=f"{_ROOT}/{name}", visual_color=rgba)
        if ghost:
            # The base never moves: its ghost would only tint the real one.
            for geom in self.hexapod.visual_model.geometryObjects:
                if geom.parentJoint == 0:
                    node = viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)
                    self._vis[node].set_property("visible", False)
        return viz

    def _setup_scene(self) -> None:
        shapes.setup_scene(self._vis, _ROOT, self.camera)
        for name in ("uncertainty/ellipsoid", "uncertainty/cone", "reference", "reference_tcp"):
            self._set_visible(name, False)

    def _set_visible(self, name: str, visible: bool) -> None:
        self._vis[f"{_ROOT}/{name}"].set_property("visible", bool(visible))

    # -- labels -------------------------------------------------------------
    def _label(self, slot: str, lines: list[str]) -> None:
        """Write ``lines`` at label ``slot``: ``status`` on top, ``legend``, then ``struts``."""
        height = float(self.hexapod.geometry.home_pose[2])
        shapes.write_label(self._vis[f"{_ROOT}/labels/{slot}"], lines, self.camera,
                           top=height + {"status": 0.46, "legend": 0.34}.get(slot, 0.2),
                           left=0.45 * height,
                           backing_rgb=scene.WARNING_RGB if slot == "status" else None)

    # -- what is shown ------------------------------------------------------
    def _platform_pose(self, pose: pin.SE3 | np.ndarray, of: str) -> np.ndarray:
        if of not in ("tcp", "platform"):
            raise DataError(f"of={of!r}: expected 'tcp' or 'platform'")
        try:
            x = as_xyzquat(pose)
        except KinematicsError as exc:
            # A malformed pose is bad input, not an unreachable one.
            raise DataError(str(exc)) from None
        if x.shape != (7,):
            raise DataError(f"pose: shape {x.shape}; expected one XYZQUAT pose (7,)")
        if of == "platform":
            return x
        return _tcp_to_platform(x, self.hexapod.geometry.T_platform_tcp)

    def _configuration(self, platform_pose: np.ndarray) -> np.ndarray:
        """``q`` of the pose; ``KinematicsError`` if a strut leaves its stroke or cone."""
        g = self.hexapod.geometry
        check_reachable(g.base_anchors, g.platform_anchors, platform_pose, g.limits)
        return self.hexapod.configuration(platform_pose)

    def show(
        self,
        pose: pin.SE3 | np.ndarray,
        *,
        of: str = "tcp",
        covariance: np.ndarray | None = None,
        reference: pin.SE3 | np.ndarray | None = None,
        strut_values: np.ndarray | None = None,
    ) -> bool:
        """Place the machine at ``pose`` and update the overlays given.

        Parameters
        ----------
        pose
            ``T_base_tcp`` (``of="tcp"``, the estimator's output) or
            ``T_base_platform`` (``of="platform"``): ``pinocchio.SE3`` or XYZQUAT (7,).
        covariance
            ``(6, 6)`` TCP pose covariance (local, ``[linear, angular]``) [m², rad²]:
            draws the ellipsoid and cone; ``None`` leaves them as they are.
        reference
            The reference pose, same frame as ``pose``: draws the ghost.
        strut_values
            ``(6,)`` per-strut σ or residual [m]: colours the struts.

        Returns
        -------
        bool
            ``False`` if ``pose`` is unreachable: the last good pose stays,
            :attr:`status` says why and an :class:`UnreachablePoseWarning` is issued.
        """
        platform = self._platform_pose(pose, of)
        try:
            q = self._configuration(platform)
        except KinematicsError as exc:
            self._report_unreachable(str(exc))
            ok = False
        else:
            self._machine.display(q)
            self._good, self._pose, ok = (q, platform), as_xyzquat(pose), True
            self._place_overlays()
            if self.status:
                self.status = ""
                self._vis[f"{_ROOT}/labels/status"].delete()
        if reference is not None:
            self.set_reference(reference, of=of)
        if covariance is not None:
            self.set_covariance(covariance)
        if strut_values is not None:
            self.set_strut_values(strut_values)
        return ok

    def _report_unreachable(self, reason: str) -> None:
        kept = "the last good pose" if self._good is not None else "nothing"
        self.status = f"pose unreachable ({reason}); showing {kept}"
        warnings.warn(self.status, UnreachablePoseWarning, stacklevel=3)
        self._label("status", ["POSE UNREACHABLE - showing last good pose", reason])

    @property
    def pose(self) -> np.ndarray | None:
        """The XYZQUAT pose (7,) on screen, in the frame it was given."""
        return None if self._pose is None else self._pose.copy()

    def set_reference(self, reference: pin.SE3 | np.ndarray | None, *, of: str = "tcp") -> None:
        """Show the translucent ghost machine at ``reference`` (``None`` hides it)."""
        if reference is None:
            self._reference = None
            self._set_visible("reference", False)
            self._set_visible("reference_tcp", False)
            return
        platform = self._platform_pose(reference, of)
        try:
            q = self._configuration(platform)
        except KinematicsError as exc:
            self._report_unreachable(f"reference: {exc}")
            return
        self._ghost.display(q)
        self._reference = (q, platform)
        self._set_visible("reference", True)
        self._set_visible("reference_tcp", True)
        self._place_overlays()

    def set_covariance(
        self, covariance: np.ndarray | None, *, n_sigma: float = 2.0, scale: float | None = None,
        angle_scale: float | None = None,
    ) -> tuple[float, float]:
        """Draw the TCP position ellipsoid and tool-axis tilt cone of ``covariance``.

        Parameters
        ----------
        covariance
            ``(6, 6)`` [m², rad²], local tangent ``[linear, angular]``; ``None`` hides both.
        n_sigma
            Standard deviations the shapes span (2: the 2σ ellipsoid).
        scale, angle_scale
            Magnifications of the ellipsoid and of the cone's half-angles;
            ``None`` picks a power of ten that makes them visible.

        Returns
        -------
        tuple of float
            The ``(scale, angle_scale)`` used, also written in the legend.
        """
        shown = covariance is not None
        self._set_visible("uncertainty/ellipsoid", shown)
        self._set_visible("uncertainty/cone", shown)
        if not shown:
            self._shapes = None
            self._vis[f"{_ROOT}/labels/legend"].delete()
            return (1.0, 1.0)
        ellipsoid = scene.position_ellipsoid(covariance, n_sigma=n_sigma, scale=scale)
        cone = scene.tilt_cone(covariance, n_sigma=n_sigma, scale=angle_scale)
        self._shapes = (ellipsoid, cone)
        self._place_overlays()
        self._label("legend", scene.legend_lines(ellipsoid.scale, cone.scale, n_sigma))
        return ellipsoid.scale, cone.scale

    def _tcp_matrix(self, platform: np.ndarray) -> np.ndarray:
        return (pin.XYZQUATToSE3(platform) * self.hexapod.geometry.T_platform_tcp).homogeneous

    def _placements(
        self, platform: np.ndarray, reference: np.ndarray | None,
        shapes_: tuple[scene.UncertaintyShape, scene.UncertaintyShape] | None,
    ) -> dict[str, np.ndarray]:
        ellipsoid, cone = shapes_ if shapes_ is not None else (None, None)
        return shapes.overlay_placements(
            self._tcp_matrix(platform), ellipsoid, cone,
            None if reference is None else self._tcp_matrix(reference),
            error_scale=ellipsoid.scale if ellipsoid is not None else 1.0,
        )

    def _place_overlays(self) -> None:
        if self._good is None:
            return
        reference = None if self._reference is None else self._reference[1]
        for path, matrix in self._placements(self._good[1], reference, self._shapes).items():
            self._vis[f"{_ROOT}/{path}"].set_transform(matrix)

    def _write_frame(
        self, target: object, pose: np.ndarray, reference: np.ndarray | None,
        shapes_: tuple[scene.UncertaintyShape, scene.UncertaintyShape] | None,
    ) -> bool:
        """Write one animation frame into ``target`` (a meshcat animation frame); False if unreachable."""
        ok = True
        platform = self._platform_pose(pose, "tcp")
        try:
            self._frame = (self._configuration(platform), platform)
        except KinematicsError:
            ok = False
        if self._frame is None:
            return False
        placed_reference = None
        if reference is not None:
            reference_platform = self._platform_pose(reference, "tcp")
            with contextlib.suppress(KinematicsError):
                placed_reference = (self._configuration(reference_platform), reference_platform)
        for viz, placed in ((self._machine, self._frame), (self._ghost, placed_reference)):
            if placed is None:
                continue
            saved, viz.viewer = viz.viewer, target
            try:
                viz.display(placed[0])
            finally:
                viz.viewer = saved
        reference_platform = None if placed_reference is None else placed_reference[1]
        for path, matrix in self._placements(self._frame[1], reference_platform, shapes_).items():
            rigid, scale = shapes.split_scale(matrix)
            target[f"{_ROOT}/{path}"].set_transform(rigid)
            target[f"{_ROOT}/{path}"].set_property("scale", "vector3", [float(v) for v in scale])
        return ok

    def set_strut_values(
        self, values: np.ndarray | None, *, vmax: float | None = None,
        label: str = "strut value",
    ) -> None:
        """Colour each strut body by ``values`` (6,) [m], pale (0) to dark red (``vmax``).

        ``values`` is e.g. each fused length's σ or its residual; ``label``
        names it in the legend. ``None`` restores the URDF colour.
        """
        node = self._vis[f"{_ROOT}/labels/struts"]
        if values is None:
            colours = np.tile(scene.STRUT_RGB, (6, 1))
            node.delete()
        else:
            colours = scene.strut_colours(values, vmax=vmax)
            top = float(np.max(np.abs(values))) if vmax is None else float(vmax)
            self._label("struts", [f"struts: {label}, dark red = {1e6 * top:.3g} µm"])
        for leg, rgb in enumerate(colours, start=1):
            for path in self._strut_nodes(leg):
                self._vis[path].set_property("color", [*map(float, rgb), 1.0])

    def _strut_nodes(self, leg: int) -> list[str]:
        return [self._machine.getViewerNodeName(g, pin.GeometryType.VISUAL)
                for g in self.hexapod.visual_model.geometryObjects
                if g.name.startswith(f"leg{leg}_cylinder")]

    # -- output -------------------------------------------------------------
    @property
    def meshcat(self) -> meshcat.Visualizer:
        """The underlying ``meshcat.Visualizer``, to add objects of your own."""
        if self._vis is None:
            raise ViewerError("viewer: closed")
        return self._vis

    @property
    def url(self) -> str:
        """Address of the live page, e.g. ``http://127.0.0.1:7000/static/``."""
        return self.server.web_url

    def static_html(self) -> str:
        """The current scene (and animation) as one standalone HTML page."""
        if not self.server.running:
            raise ViewerError("meshcat server: not running (stopped or crashed)")
        try:
            return self._vis.static_html()
        except zmq.error.ZMQError as exc:
            raise ViewerError(
                f"meshcat server: no reply within {_REPLY_TIMEOUT_MS / 1000:g} s ({exc})") from None

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` to ``path`` (works offline, no server needed to view)."""
        from hexapod.io.safe_write import atomic_write

        path = Path(path)
        html = self.static_html()
        with atomic_write(path, "w") as handle:
            handle.write(html)
        return path

    def close(self) -> None:
        """Disconnect and stop the server if this viewer started it; safe to repeat."""
        vis = getattr(self, "_vis", None)
        if vis is not None:
            vis.window.zmq_socket.close(linger=0)
            self._vis = None
        if self._owns_server:
            self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.hexapod!r}, {self.server!r})"

