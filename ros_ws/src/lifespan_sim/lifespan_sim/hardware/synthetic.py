"""
A synthetic table scene for dry runs and tests of the hardware path without a robot.

:class:`SyntheticTable` renders what an oblique camera would see of the table: four ArUco
board markers at known table corners and the object's red dot, through a fixed
homography. Coupled to a :class:`~lifespan_sim.hardware.fake_rtde.FakeUr`
(:meth:`SyntheticTable.attach`), the object is pushed kinematically by the tool's front
face: a segment of half-width ``face_half_width_m`` across y, ``contact_m`` ahead of the
TCP in +x. An object whose centre the face has passed (and within its width) is moved to
the face, in x only. It is a stand-in for the camera and the world at the edge
of hardware this project does not have, not a physics model.
"""

from typing import Dict, List, Tuple

import cv2
from lifespan_sim.hardware.perception import DICTIONARY
import numpy as np

#: table canvas resolution (m per pixel) and size (pixels)
SCALE_M = 0.5e-3
CANVAS = (1200, 800)
#: the canvas spans table x 0.1..0.7 m, y -0.2..0.2 m (base frame)
ORIGIN_M = (0.1, -0.2)


def to_canvas(x: float, y: float) -> Tuple[float, float]:
    """Return the canvas pixel centre of table point (x, y) (m, base frame)."""
    return (x - ORIGIN_M[0]) / SCALE_M - 0.5, (y - ORIGIN_M[1]) / SCALE_M - 0.5


class SyntheticTable:
    """The synthetic scene (see the module docstring)."""

    def __init__(self, object_xy=(0.44, 0.0), contact_m: float = 0.07,
                 face_half_width_m: float = 0.06, tilt_px: int = 80, image_size=(1280, 960)):
        self.object_xy = np.asarray(object_xy, dtype=float)
        self.contact_m = float(contact_m)
        self.face_half_width_m = float(face_half_width_m)
        self.image_size = tuple(image_size)
        self.hide_object = False
        w, h = CANVAS
        src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
        dst = np.float32([[180 + tilt_px, 150], [1100 - tilt_px, 130], [1240, 900], [40, 880]])
        self.warp = cv2.getPerspectiveTransform(src, dst)
        self.board: Dict[int, List[Tuple[float, float]]] = {}
        self._background = np.full((h, w, 3), 235, np.uint8)
        dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
        side = 80
        for k, (u0, v0) in enumerate([(60, 60), (w - 140, 60), (w - 140, h - 140),
                                      (60, h - 140)]):
            self._background[v0:v0 + side, u0:u0 + side] = cv2.cvtColor(
                cv2.aruco.generateImageMarker(dictionary, k, side), cv2.COLOR_GRAY2BGR)
            corners = [(u0, v0), (u0 + side, v0), (u0 + side, v0 + side), (u0, v0 + side)]
            self.board[k] = [(ORIGIN_M[0] + u * SCALE_M, ORIGIN_M[1] + v * SCALE_M)
                             for u, v in corners]

    def render(self) -> np.ndarray:
        """Return the camera image of the scene now (BGR)."""
        canvas = self._background.copy()
        if not self.hide_object:
            u, v = to_canvas(*self.object_xy)
            cv2.circle(canvas, (int(round(u * 16)), int(round(v * 16))), 24 * 16,
                       (20, 20, 220), -1, lineType=cv2.LINE_AA, shift=4)
        return cv2.warpPerspective(canvas, self.warp, self.image_size, flags=cv2.INTER_LINEAR,
                                   borderValue=(90, 90, 90))

    def push(self, tcp_xy) -> None:
        """Move the object to the tool's face if the face has reached it."""
        face_x = float(tcp_xy[0]) + self.contact_m
        dx, dy = face_x - self.object_xy[0], self.object_xy[1] - float(tcp_xy[1])
        if 0.0 < dx < self.contact_m and abs(dy) <= self.face_half_width_m:
            self.object_xy = np.array([face_x, self.object_xy[1]])

    def attach(self, fake_ur) -> None:
        """Push the object after every moveL of ``fake_ur`` (a FakeUr)."""
        table = self
        original = fake_ur.control

        def control():
            c = original()
            move = c.moveL

            def move_and_push(pose, *args):
                ok = move(pose, *args)
                if ok:
                    table.push(pose[:2])
                return ok
            c.moveL = move_and_push
            return c
        fake_ur.control = control

    def source(self):
        """Return a camera source of this scene (its read gives an image and a stamp)."""
        table = self

        class Source:
            stamp = 0.0

            def read(self):
                self.stamp += 1 / 30
                return table.render(), self.stamp
        return Source()
