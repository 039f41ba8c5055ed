"""The hexapod in viser: base, six legs coloured by force, platform, grips, specimen, wrench.

Built once from the machine geometry; :meth:`Platform3D.show` moves it to one sample row. Only
the view's thread calls ``show`` (viser handles may be set from any thread; one writer keeps the
frames coherent).
"""

from __future__ import annotations

import numpy as np
import viser

from engine import channels as ch
from engine.kinematics import Hexapod

from . import geometry as geo

_DISP = ch.span("disp")
_MEAS = ch.span("meas")
_CMD = ch.span("cmd")
_LEGF = slice(ch.INDEX["leg_force_1"], ch.INDEX["leg_force_1"] + 6)
STEEL = (150, 155, 165)
ALU = (205, 208, 214)


class Platform3D:
    """Scene nodes of the machine and their per-frame update."""

    def __init__(self, server: viser.ViserServer, hexapod: Hexapod, force_limit_n: float) -> None:
        self._hexapod = hexapod
        self._limit = force_limit_n
        g = hexapod.geometry
        scene = server.scene
        scene.set_up_direction("+z")
        server.initial_camera.position = (1.1, -1.0, 0.75)
        server.initial_camera.look_at = (0.0, 0.0, 0.2)
        scene.add_grid("/floor", width=2.0, height=2.0, cell_size=0.1, position=(0, 0, -0.031))
        scene.add_cylinder(
            "/base",
            radius=g.base_radius_m * 1.12,
            height=0.06,
            color=STEEL,
            position=(0.0, 0.0, -0.03),
        )
        for i, b in enumerate(hexapod.B):
            scene.add_icosphere(
                f"/base/joint_{i + 1}",
                radius=0.022,
                color=(60, 60, 70),
                position=tuple(b + np.array([0, 0, 0.03])),
            )
        scene.add_box(
            "/grip_lower",
            color=(90, 95, 110),
            dimensions=(0.07, 0.07, geo.GRIP_LENGTH_M),
            position=(0.0, 0.0, geo.GRIP_LENGTH_M / 2),
        )
        self.platform = scene.add_frame(
            "/platform",
            show_axes=True,
            axes_length=0.08,
            axes_radius=0.004,
            position=tuple(hexapod.home.p),
        )
        scene.add_cylinder(
            "/platform/plate",
            radius=g.platform_radius_m * 1.2,
            height=0.03,
            color=ALU,
            position=(0.0, 0.0, 0.015),
        )
        scene.add_box(
            "/platform/grip_upper",
            color=(90, 95, 110),
            dimensions=(0.07, 0.07, geo.GRIP_LENGTH_M),
            position=(0, 0, -geo.GRIP_LENGTH_M / 2),
        )
        self.legs = [
            scene.add_cylinder(f"/legs/leg_{i + 1}", radius=0.018, height=1.0, color=(170,) * 3)
            for i in range(6)
        ]
        for i, b in enumerate(hexapod.B):  # leg numbers at the base joints (they barely move)
            scene.add_label(
                f"/legs/label_{i + 1}",
                f"leg {i + 1}",
                font_screen_scale=0.7,
                position=tuple(b + np.array([0.0, 0.0, 0.08])),
            )
        self.specimen = scene.add_cylinder(
            "/specimen", radius=0.012, height=1.0, color=(230, 160, 40)
        )
        self.arrows = scene.add_arrows(
            "/wrench",
            points=np.tile([[[0.0, 0.0, 0.0], [0.0, 0.0, 1e-3]]], (3, 1, 1)),
            colors=np.array([[220, 30, 30], [140, 60, 220], [120, 120, 120]], dtype=np.uint8),
            shaft_radius=0.006,
            head_radius=0.016,
            head_length=0.03,
        )
        self.scale = 200.0
        self._colours: np.ndarray | None = None
        self.show(np.zeros(ch.N_CHANNELS))

    def show(self, row: np.ndarray) -> None:
        """Draw the machine at one sample row (SI values, full channel order)."""
        pose = geo.platform_pose(self._hexapod, row[_DISP], self.scale)
        self.platform.position = pose.p
        self.platform.wxyz = geo.wxyz(pose.R)
        ends = geo.leg_ends(self._hexapod, pose)
        colours = geo.force_colours(row[_LEGF], self._limit)
        recolour = self._colours is None or not np.array_equal(colours, self._colours)
        for i, leg in enumerate(self.legs):
            mid, q, length = geo.segment(ends[i, 0], ends[i, 1])
            leg.position, leg.wxyz, leg.scale = mid, q, (1.0, 1.0, length)
            if recolour:
                leg.color = tuple(int(c) for c in colours[i])
        self._colours = colours
        lower, upper = geo.specimen_ends(pose)
        mid, q, length = geo.segment(lower, upper)
        self.specimen.position, self.specimen.wxyz = mid, q
        self.specimen.scale = (1.0, 1.0, length)
        self.arrows.points = geo.wrench_arrows(pose, row[_MEAS], row[_CMD]).astype(np.float32)
