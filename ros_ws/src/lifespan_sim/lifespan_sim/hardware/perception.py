"""
Perception for the real-robot path: the object from a red dot, the door from an ArUco marker.

- :func:`red_dot` finds the red marker's centroid (HSV threshold, both red hue bands, the
  largest blob's moments) in pixels.
- :class:`TablePlane` maps pixels to table-plane coordinates (m) through a homography
  calibrated from an ArUco board whose marker corners are known on the table
  (:meth:`TablePlane.calibrate`; saved and loaded as JSON).
- :func:`marker_pose` gives an ArUco marker's pose in the camera frame
  (``cv2.aruco.ArucoDetector`` and ``cv2.solvePnP`` with ``SOLVEPNP_IPPE_SQUARE``, corners
  TL, TR, BR, BL), and :func:`door_angle` the door's rotation about its hinge from the
  marker's pose against its pose with the door shut.
- :class:`Tracking` counts frames without a measurement: more than ``max_lost`` (3) in a
  row means the arm must stop.

Camera sources have ``read() -> (BGR image, stamp_s)``: :class:`ImageFiles` (a list of
files, for tests and replays) and :class:`RealSenseColor` (pyrealsense2, imported only
when built).
"""

from dataclasses import dataclass
import json
import pathlib
from typing import Dict, Optional, Sequence, Tuple

import cv2
import numpy as np

DICTIONARY = cv2.aruco.DICT_4X4_50
#: cv2.undistortPoints's stopping rule (OpenCV's default of 5 iterations leaves
#: tenths of a pixel at the image corners of a k1 = -0.1 lens).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)


def detector() -> 'cv2.aruco.ArucoDetector':
    """Return an ArUco detector of the project's dictionary (4x4, 50 ids), sub-pixel corners."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementMaxIterations = 100
    params.cornerRefinementMinAccuracy = 0.005
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(DICTIONARY), params)


def detect(image: np.ndarray) -> Dict[int, np.ndarray]:
    """Return {marker id: its 4 corners (TL, TR, BR, BL) in pixels} found in ``image``."""
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    corners, ids, _ = detector().detectMarkers(gray)
    if ids is None:
        return {}
    return {int(i): c.reshape(4, 2).astype(float) for i, c in zip(ids.reshape(-1), corners)}


def red_dot(image: np.ndarray, min_area_px: float = 20.0,
            saturation_min: int = 120, value_min: int = 80) -> Optional[Tuple[float, float]]:
    """Return the centroid (u, v) of the largest red blob, or None if there is none."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    low = cv2.inRange(hsv, (0, saturation_min, value_min), (10, 255, 255))
    high = cv2.inRange(hsv, (170, saturation_min, value_min), (180, 255, 255))
    mask = cv2.bitwise_or(low, high)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    blob = max(contours, key=cv2.contourArea)
    m = cv2.moments(blob)
    if m['m00'] < min_area_px:
        return None
    return m['m10'] / m['m00'], m['m01'] / m['m00']


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole camera: focal lengths and principal point (px), distortion coefficients."""

    fx: float
    fy: float
    cx: float
    cy: float
    distortion: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        """Return the 3x3 camera matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


class TablePlane:
    """
    Pixels to table coordinates (m) of a horizontal plane at ``dot_height_m`` above the table.

    The homography is fitted from ArUco board markers lying on the table
    (:meth:`calibrate`). The red dot sits on top of the object, ``dot_height_m`` above the
    table (the task's object height): mapped through the table's homography it would be
    off by tens of millimetres (77-104 mm for a 0.10 m object seen obliquely). With the
    camera's intrinsics the table's pose in the camera frame is recovered from the
    homography (``K^-1 H^-1 = [r1 r2 t]`` up to scale), and the homography of the plane
    ``dot_height_m`` above it is ``K [r1 r2 t + h r3]``. With the intrinsics' distortion
    coefficients every pixel (board corners and dot) is undistorted first
    (``cv2.undistortPoints``).

    :param homography: 3x3 matrix, undistorted pixel (u, v, 1) -> table (x, y, w), at z = 0.
    :param intrinsics: the camera's (None: pixels are used as they are, and the dot must
        lie on the table).
    :param dot_height_m: the height of the tracked dot above the table plane.
    """

    def __init__(self, homography: np.ndarray, intrinsics: Optional['Intrinsics'] = None,
                 dot_height_m: float = 0.0):
        h = np.asarray(homography, dtype=float)
        if h.shape != (3, 3) or not np.all(np.isfinite(h)):
            raise ValueError('a homography is a finite 3x3 matrix')
        if not (np.isfinite(dot_height_m) and 0.0 <= dot_height_m <= 0.5):
            raise ValueError('dot_height_m must lie in [0, 0.5] m, got %r' % dot_height_m)
        if dot_height_m > 0 and intrinsics is None:
            raise ValueError('a dot above the table (dot_height_m > 0) needs the camera '
                             'intrinsics')
        self.homography, self.intrinsics = h, intrinsics
        self.dot_height_m = float(dot_height_m)
        self._at_height = self._plane_homography(self.dot_height_m)

    @classmethod
    def calibrate(cls, image: np.ndarray, board: Dict[int, Sequence[Sequence[float]]],
                  min_markers: int = 2, intrinsics: Optional['Intrinsics'] = None,
                  dot_height_m: float = 0.0) -> 'TablePlane':
        """
        Fit the homography from a board of markers with known table corners.

        :param board: {marker id: its corners TL, TR, BR, BL on the table (m)}.
        """
        found = detect(image)
        common = sorted(set(found) & set(board))
        if len(common) < min_markers:
            raise ValueError('calibration needs %d board markers in view, saw %d (ids %s)'
                             % (min_markers, len(common), sorted(found)))
        px = undistort(np.concatenate([found[i] for i in common]), intrinsics)
        table = np.concatenate([np.asarray(board[i], dtype=float) for i in common])
        h, _ = cv2.findHomography(px, table, 0)
        if h is None:
            raise ValueError('the board markers give no homography')
        return cls(h, intrinsics, dot_height_m)

    def _plane_homography(self, height_m: float) -> np.ndarray:
        """Return the pixel -> (x, y) homography of the plane ``height_m`` above the table."""
        if height_m == 0.0:
            return self.homography
        k = self.intrinsics.matrix
        m = np.linalg.inv(k) @ np.linalg.inv(self.homography)   # ~ [r1 r2 t]
        scale = 1.0 / np.linalg.norm(m[:, 0])
        if m[2, 2] * scale < 0:                      # the table lies in front of the camera
            scale = -scale
        r1, r2, t = m[:, 0] * scale, m[:, 1] * scale, m[:, 2] * scale
        r3 = np.cross(r1, r2)
        r3 /= np.linalg.norm(r3)
        if r3 @ -t < 0:                              # table z points towards the camera
            r3 = -r3
        return np.linalg.inv(k @ np.column_stack([r1, r2, t + height_m * r3]))

    def to_table(self, u: float, v: float) -> Tuple[float, float]:
        """Return the table (x, y), m, of the dot seen at pixel (u, v)."""
        uu, vv = undistort(np.array([[u, v]], dtype=float), self.intrinsics)[0]
        p = self._at_height @ np.array([uu, vv, 1.0])
        return float(p[0] / p[2]), float(p[1] / p[2])

    def to_table_plane(self, u: float, v: float) -> Tuple[float, float]:
        """Return the (x, y), m, of pixel (u, v) on the table itself (z = 0)."""
        uu, vv = undistort(np.array([[u, v]], dtype=float), self.intrinsics)[0]
        p = self.homography @ np.array([uu, vv, 1.0])
        return float(p[0] / p[2]), float(p[1] / p[2])

    def save(self, path) -> None:
        """Write the homography, intrinsics and dot height as JSON (atomically)."""
        from lifespan_tools.atomic import atomic_write
        i = self.intrinsics
        atomic_write(pathlib.Path(path), json.dumps({
            'homography': self.homography.tolist(), 'dot_height_m': self.dot_height_m,
            'intrinsics': None if i is None else [i.fx, i.fy, i.cx, i.cy,
                                                  list(i.distortion)]}))

    @classmethod
    def load(cls, path) -> 'TablePlane':
        """Read :meth:`save`'s file (a file of the homography alone loads too)."""
        try:
            d = json.loads(pathlib.Path(path).read_text())
            intrinsics = None
            if d.get('intrinsics') is not None:
                fx, fy, cx, cy, dist = d['intrinsics']
                intrinsics = Intrinsics(fx, fy, cx, cy, tuple(dist))
            return cls(np.array(d['homography'], dtype=float), intrinsics,
                       float(d.get('dot_height_m', 0.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError('%s is not a table calibration: %s' % (path, exc)) from exc


def undistort(pixels: np.ndarray, intrinsics: Optional['Intrinsics']) -> np.ndarray:
    """Return (n, 2) pixels with the lens distortion removed (as they are if no intrinsics)."""
    pixels = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if intrinsics is None or not any(intrinsics.distortion):
        return pixels
    k = intrinsics.matrix
    out = cv2.undistortPoints(pixels.reshape(-1, 1, 2), k,
                              np.asarray(intrinsics.distortion, dtype=float), R=None, P=k,
                              criteria=UNDISTORT_CRITERIA)
    return out.reshape(-1, 2)


def marker_pose(image: np.ndarray, intrinsics: Intrinsics, marker_id: int,
                size_m: float) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """Return (R, t) of marker ``marker_id`` in the camera frame, or None if not seen."""
    corners = detect(image).get(int(marker_id))
    if corners is None:
        return None
    s = size_m / 2.0
    obj = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]], dtype=float)
    ok, rvec, tvec = cv2.solvePnP(obj, corners, intrinsics.matrix,
                                  np.asarray(intrinsics.distortion, dtype=float),
                                  flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        return None
    return cv2.Rodrigues(rvec)[0], tvec.reshape(3)


def door_angle(rotation: np.ndarray, shut_rotation: np.ndarray,
               hinge_axis_camera: Sequence[float]) -> float:
    """
    Return the door's rotation (rad) about its hinge since it was shut.

    :param rotation: the marker's rotation in the camera frame now.
    :param shut_rotation: the same with the door shut (the calibration).
    :param hinge_axis_camera: the hinge's direction in the camera frame (the sign sets
        which way is open).
    """
    rel = rotation @ shut_rotation.T                         # camera-frame rotation
    rvec = cv2.Rodrigues(rel)[0].reshape(3)
    axis = np.asarray(hinge_axis_camera, dtype=float)
    return float(rvec @ (axis / np.linalg.norm(axis)))


class Tracking:
    """Counts frames without a measurement; :attr:`lost` once more than ``max_lost``."""

    def __init__(self, max_lost: int = 3):
        self.max_lost, self.missed, self.last = int(max_lost), 0, None

    def update(self, measurement) -> None:
        """Record one frame's measurement (None: not found)."""
        if measurement is None:
            self.missed += 1
        else:
            self.missed, self.last = 0, measurement

    @property
    def lost(self) -> bool:
        """Return True once more than ``max_lost`` frames in a row had no measurement."""
        return self.missed > self.max_lost


class ImageFiles:
    """A camera source over image files (tests, replays)."""

    def __init__(self, paths: Sequence, period_s: float = 1 / 30):
        self.paths, self.period_s, self.index = [pathlib.Path(p) for p in paths], period_s, 0

    def read(self) -> Tuple[np.ndarray, float]:
        """Return the next image and its time stamp; IOError at the end."""
        if self.index >= len(self.paths):
            raise IOError('no more images')
        path = self.paths[self.index]
        self.index += 1
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise IOError('%s is not an image' % path)
        return image, self.index * self.period_s


def realsense_intrinsics(i, rs) -> 'Intrinsics':
    """
    Return the :class:`Intrinsics` of a ``pyrealsense2.intrinsics``, honouring its model.

    ``brown_conrady`` is OpenCV's model (k1, k2, p1, p2, k3); ``modified_brown_conrady``
    differs only in applying the tangential terms to the radially distorted point, which
    OpenCV's model approximates; ``none`` (or all-zero coefficients) is no distortion.
    ``inverse_brown_conrady`` (the model run the other way round), ``ftheta`` and
    ``kannala_brandt4`` are not OpenCV's pinhole model: ValueError, calibrate the colour
    camera with OpenCV and give its coefficients instead.
    """
    coeffs = tuple(float(c) for c in i.coeffs)
    model = i.model
    same = (rs.distortion.brown_conrady, rs.distortion.modified_brown_conrady)
    if model == rs.distortion.none or not any(coeffs):
        coeffs = (0.0,) * 5
    elif model not in same:
        raise ValueError('the RealSense reports a %s distortion model, which is not '
                         "OpenCV's: calibrate the colour camera with OpenCV and pass its "
                         'coefficients (--intrinsics fx,fy,cx,cy,k1,k2,p1,p2,k3)' % model)
    return Intrinsics(float(i.fx), float(i.fy), float(i.ppx), float(i.ppy), coeffs[:5])


class RealSenseColor:
    """The RealSense colour stream (pyrealsense2), with the stream's intrinsics."""

    def __init__(self, width: int = 640, height: int = 480, fps: int = 30):
        import pyrealsense2 as rs
        self._rs = rs
        self.pipeline = rs.pipeline()
        config = rs.config()
        config.enable_stream(rs.stream.color, width, height, rs.format.bgr8, fps)
        profile = self.pipeline.start(config)                 # RuntimeError: no device
        i = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = realsense_intrinsics(i, rs)

    def read(self, timeout_ms: int = 1000) -> Tuple[np.ndarray, float]:
        """Return the next colour frame and its time stamp (s)."""
        frames = self.pipeline.wait_for_frames(timeout_ms)
        color = frames.get_color_frame()
        return np.asanyarray(color.get_data()).copy(), color.get_timestamp() / 1e3

    def close(self) -> None:
        """Stop the pipeline."""
        self.pipeline.stop()
