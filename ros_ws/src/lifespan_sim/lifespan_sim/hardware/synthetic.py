"""
Synthetic scenes for dry runs and tests of the hardware path without a robot.

:class:`SyntheticTable` renders what an oblique camera would see of the table: four ArUco
board markers at known table corners and the object's red dot, through a fixed
homography. Coupled to a :class:`~lifespan_sim.hardware.fake_rtde.FakeUr`
(:meth:`SyntheticTable.attach`), the object is pushed kinematically by the tool's front
face: a segment of half-width ``face_half_width_m`` across y, ``contact_m`` ahead of the
TCP in +x. An object whose centre the face has passed (and within its width) is moved to
the face, in x only. It is a stand-in for the camera and the world at the edge
of hardware this project does not have, not a physics model.

:func:`render_markers` draws ArUco markers at 3D poses through a pinhole camera
(supersampled: a camera integrates light over each pixel); :class:`SyntheticDoor` uses it
for the Door-Opening scene (:mod:`lifespan_sim.hardware.door`).
"""

from typing import Dict, List, Sequence, Tuple

import cv2
from lifespan_sim.hardware.perception import DICTIONARY, UNDISTORT_CRITERIA
import numpy as np

#: table canvas resolution (m per pixel) and size (pixels)
SCALE_M = 0.5e-3
CANVAS = (1200, 800)
#: the canvas spans table x 0.1..0.7 m, y -0.2..0.2 m (base frame)
ORIGIN_M = (0.1, -0.2)


def marker_image(marker_id: int, side_px: int, quiet_px: int) -> np.ndarray:
    """Return marker ``marker_id`` (grey) with a white quiet zone around it."""
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    m = cv2.aruco.generateImageMarker(dictionary, int(marker_id), side_px)
    return cv2.copyMakeBorder(m, quiet_px, quiet_px, quiet_px, quiet_px,
                              cv2.BORDER_CONSTANT, value=255)


def render_markers(markers, camera_matrix: np.ndarray, image_size=(1280, 960),
                   supersample: int = 4, background=(128, 128, 128), side_px: int = 400,
                   quiet_px: int = 80) -> np.ndarray:
    """
    Return a BGR image of ArUco markers at poses in the camera frame.

    :param markers: ``(marker_id, R, t, size_m)`` each: the marker's rotation and centre
        in the camera frame (m), its black square's side (m). Later ones cover earlier.
    :param camera_matrix: the 3x3 intrinsics K.
    """
    w, h = image_size
    s = float(supersample)
    big = np.full((h * supersample, w * supersample, 3), background, np.uint8)
    # pixel centres: x_s = s x + (s - 1) / 2
    up = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1]])
    for marker_id, r, t, size_m in markers:
        img = cv2.cvtColor(marker_image(marker_id, side_px, quiet_px), cv2.COLOR_GRAY2BGR)
        total = side_px + 2 * quiet_px
        p = size_m / side_px                               # metres per marker pixel
        half = total * p / 2
        # marker pixel centre (u, v) -> its plane (X, Y) = ((u + .5) p - half, half - (v + .5) p)
        a = np.array([[p, 0, 0.5 * p - half], [0, -p, half - 0.5 * p], [0, 0, 1]])
        hom = up @ camera_matrix @ np.column_stack([r[:, 0], r[:, 1], t]) @ a
        warped = cv2.warpPerspective(img, hom, (w * supersample, h * supersample),
                                     flags=cv2.INTER_LINEAR, borderValue=(0, 0, 0))
        mask = cv2.warpPerspective(np.full(img.shape[:2], 255, np.uint8), hom,
                                   (w * supersample, h * supersample), flags=cv2.INTER_NEAREST)
        big[mask > 0] = warped[mask > 0]
    return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)


def distort_image(image: np.ndarray, camera_matrix: np.ndarray,
                  distortion: Sequence[float], border=(90, 90, 90)) -> np.ndarray:
    """
    Return what a lens with ``distortion`` (OpenCV's model) makes of an ideal image.

    Each output pixel looks up the ideal image where its undistorted position lies
    (``cv2.undistortPoints``, then ``cv2.remap``).
    """
    h, w = image.shape[:2]
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    grid = np.stack([u, v], -1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(grid, camera_matrix, np.asarray(distortion, float), R=None,
                                P=camera_matrix, criteria=UNDISTORT_CRITERIA)
    ideal = ideal.reshape(h, w, 2).astype(np.float32)
    return cv2.remap(image, ideal[..., 0], ideal[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=border)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> Tuple[np.ndarray, np.ndarray]:
    """Return (R, t) of the world in a camera at ``eye`` looking at ``target`` (z forward)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.stack([x, y, z])                      # rows: camera axes in the world
    return r, -r @ eye


class ObliqueTable:
    """
    The table seen in 3D by a pinhole camera with a lens.

    Board markers lie on the table, the red dot on top of the object, ``dot_height_m``
    above it. The board has four 60 mm markers at the canvas corners; each plane (the
    table, the dot's) is drawn through its own homography ``K [r1 r2 t + z r3]``, then the
    lens distortion is applied (:func:`distort_image`).
    """

    K = np.array([[900.0, 0.0, 640.0], [0.0, 900.0, 480.0], [0.0, 0.0, 1.0]])

    def __init__(self, dot_xy=(0.44, 0.0), dot_height_m: float = 0.10,
                 distortion=(0.0, 0.0, 0.0, 0.0, 0.0), eye=(0.40, -0.45, 0.55),
                 target=(0.40, 0.0, 0.0), supersample: int = 2):
        self.dot_xy = np.asarray(dot_xy, float)
        self.dot_height_m = float(dot_height_m)
        self.distortion = tuple(float(d) for d in distortion)
        self.r, self.t = look_at(eye, target)
        self.supersample = int(supersample)
        # Seen from above, the canvas (u along x, v along y) is a mirror image of its
        # raster: each marker is drawn flipped, and its corners are named as seen.
        w, h = CANVAS
        self.background = np.full((h, w, 3), 235, np.uint8)
        self.board: Dict[int, List[Tuple[float, float]]] = {}
        dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
        side = 120
        for k, (u0, v0) in enumerate([(60, 60), (w - 180, 60), (w - 180, h - 180),
                                      (60, h - 180)]):
            patch = cv2.aruco.generateImageMarker(dictionary, k, side)[::-1]
            self.background[v0:v0 + side, u0:u0 + side] = cv2.cvtColor(
                patch, cv2.COLOR_GRAY2BGR)
            corners = [(u0, v0 + side), (u0 + side, v0 + side), (u0 + side, v0), (u0, v0)]
            self.board[k] = [(ORIGIN_M[0] + u * SCALE_M, ORIGIN_M[1] + v * SCALE_M)
                             for u, v in corners]

    def _homography(self, z: float) -> np.ndarray:
        """Canvas pixel centre -> (supersampled) image pixel, for the plane at height z."""
        s = self.supersample
        up = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1]])
        a = np.array([[SCALE_M, 0, ORIGIN_M[0] + 0.5 * SCALE_M],
                      [0, SCALE_M, ORIGIN_M[1] + 0.5 * SCALE_M], [0, 0, 1]])
        rt = np.column_stack([self.r[:, 0], self.r[:, 1], self.t + z * self.r[:, 2]])
        return up @ self.K @ rt @ a

    def render(self, size=(1280, 960)) -> np.ndarray:
        """Return the camera's image (BGR), lens distortion included."""
        w, h = size
        s = self.supersample
        big = (w * s, h * s)
        image = cv2.warpPerspective(self.background, self._homography(0.0), big,
                                    flags=cv2.INTER_LINEAR, borderValue=(90, 90, 90))
        dot = np.zeros_like(self.background)
        mask = np.zeros(dot.shape[:2], np.uint8)
        u, v = to_canvas(*self.dot_xy)
        centre = (int(round(u * 16)), int(round(v * 16)))
        cv2.circle(dot, centre, 24 * 16, (20, 20, 220), -1, lineType=cv2.LINE_AA, shift=4)
        cv2.circle(mask, centre, 24 * 16, 255, -1, lineType=cv2.LINE_AA, shift=4)
        hz = self._homography(self.dot_height_m)
        dot = cv2.warpPerspective(dot, hz, big, flags=cv2.INTER_LINEAR)
        alpha = cv2.warpPerspective(mask, hz, big, flags=cv2.INTER_LINEAR)[..., None] / 255.0
        image = (image * (1 - alpha) + dot * alpha).astype(np.uint8)
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        return distort_image(image, self.K, self.distortion) if any(self.distortion) \
            else image


def _attach_after_move(fake_ur, after) -> None:
    """Call ``after(pose)`` at every controller cycle of ``fake_ur`` (a FakeUr) that moved."""
    fake_ur.observers.append(after)


def _source(render):
    """Return a camera source whose read gives ``render()`` and a 30 Hz stamp."""
    class Source:
        stamp = 0.0

        def read(self):
            self.stamp += 1 / 30
            return render(), self.stamp
    return Source()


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
        """Push the object as ``fake_ur`` (a FakeUr) moves."""
        _attach_after_move(fake_ur, lambda pose: self.push(pose[:2]))

    def source(self):
        """Return a camera source of this scene (its read gives an image and a stamp)."""
        return _source(self.render)


def _rot(axis, angle: float) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(axis, dtype=float) * float(angle))[0]


class SyntheticDoor:
    """
    A synthetic Door-Opening scene: a door marker and a handle marker seen by a camera.

    The door turns about a vertical hinge (camera frame), the handle about the door's
    normal, carried by the door. Coupled to a FakeUr (:meth:`attach`), the TCP's offset
    from the ready pose drives them kinematically: pressing down by ``dz`` turns the
    handle by ``-dz / lever_m`` (to 45 deg); once the handle is past ``unlatch_rad`` (or
    the door is open) pulling by ``dy`` (-y) opens the door by ``-dy / pull_radius_m`` (to
    90 deg). A stand-in at the edge of the hardware, not a physics model; the tool's
    rotation does not act on it.
    """

    #: camera intrinsics of the synthetic view (640 x 480)
    K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
    DOOR_ID, HANDLE_ID = 10, 11

    def __init__(self, ready_pose, lever_m: float = 0.10, pull_radius_m: float = 0.35,
                 unlatch_rad: float = 0.25, marker_m: float = 0.06):
        self.ready = np.asarray(ready_pose, dtype=float)
        self.lever_m, self.pull_radius_m = float(lever_m), float(pull_radius_m)
        self.unlatch_rad, self.marker_m = float(unlatch_rad), float(marker_m)
        self.handle, self.door = 0.0, 0.0
        self.hide_door = False
        #: the lens's distortion coefficients (OpenCV's k1, k2, p1, p2, k3)
        self.distortion = (0.0, 0.0, 0.0, 0.0, 0.0)
        #: a door that does not close (an angle, rad), for tests of reset; None: it closes
        self.jammed_open = None
        self.hinge_axis = np.array([0.0, 1.0, 0.0])
        self.hinge_point = np.array([0.30, 0.0, 0.55])
        self.door_r0 = _rot([0, 1, 0], 0.45) @ _rot([1, 0, 0], np.pi)
        self.door_t0 = np.array([0.06, -0.06, 0.50])
        self.handle_r0 = _rot([0, 1, 0], 0.45) @ _rot([1, 0, 0], np.pi)
        self.handle_t0 = np.array([-0.06, 0.07, 0.48])
        self.handle_axis = self.handle_r0[:, 2]        # the door's normal
        self.handle_pivot = self.handle_t0 + 0.07 * self.handle_r0[:, 0]

    def move(self, pose) -> None:
        """Update the handle and the door from the TCP pose."""
        dy, dz = float(pose[1] - self.ready[1]), float(pose[2] - self.ready[2])
        self.handle = float(np.clip(-dz / self.lever_m, 0.0, np.pi / 4))
        if self.handle >= self.unlatch_rad or self.door > 1e-3:
            self.door = float(np.clip(-dy / self.pull_radius_m, 0.0, np.pi / 2))
        if self.jammed_open is not None:
            self.door = max(self.door, float(self.jammed_open))

    def poses(self):
        """Return ``[(id, R, t, size)]`` of both markers now, camera frame."""
        rd = _rot(self.hinge_axis, self.door)
        door_t = self.hinge_point + rd @ (self.door_t0 - self.hinge_point)
        rh = _rot(self.handle_axis, self.handle)
        handle_t = self.handle_pivot + rh @ (self.handle_t0 - self.handle_pivot)
        handle_t = self.hinge_point + rd @ (handle_t - self.hinge_point)
        out = [(self.HANDLE_ID, rd @ rh @ self.handle_r0, handle_t, self.marker_m)]
        if not self.hide_door:
            out.insert(0, (self.DOOR_ID, rd @ self.door_r0, door_t, self.marker_m))
        return out

    def render(self) -> np.ndarray:
        """Return the camera image of the scene now (BGR, 640 x 480), through the lens."""
        image = render_markers(self.poses(), self.K, (640, 480), side_px=240, quiet_px=48)
        if any(self.distortion):
            image = distort_image(image, self.K, self.distortion, border=(128, 128, 128))
        return image

    def attach(self, fake_ur) -> None:
        """Move the handle and the door as ``fake_ur`` moves."""
        _attach_after_move(fake_ur, self.move)

    def source(self):
        """Return a camera source of this scene."""
        return _source(self.render)
