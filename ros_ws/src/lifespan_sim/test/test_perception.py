"""Perception on synthetic frames: markers and a red dot at known poses, rendered with OpenCV."""

import math

import cv2
from lifespan_sim.hardware.perception import (DICTIONARY, door_angle, ImageFiles, Intrinsics,
                                              marker_pose, red_dot, TablePlane, Tracking)
from lifespan_sim.hardware.synthetic import render_markers
import numpy as np
import pytest

MM = 0.5e-3                                # table canvas: 0.5 mm per pixel


def table_scene(dot_xy):
    """Draw a 0.6 x 0.4 m table: 4 board markers (40 mm) and a red dot (12 mm radius)."""
    canvas = np.full((800, 1200, 3), 235, np.uint8)
    board = {}
    for k, (u0, v0) in enumerate([(60, 60), (1060, 60), (1060, 660), (60, 660)]):
        side = 80
        canvas[v0:v0 + side, u0:u0 + side] = cv2.cvtColor(
            cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(DICTIONARY),
                                          k, side), cv2.COLOR_GRAY2BGR)
        # Corners on pixel edges: table (u * s, v * s) for the edge u - 0.5 in pixel centres.
        board[k] = [(u0 * MM, v0 * MM), ((u0 + side) * MM, v0 * MM),
                    ((u0 + side) * MM, (v0 + side) * MM), (u0 * MM, (v0 + side) * MM)]
    centre = (dot_xy[0] / MM - 0.5, dot_xy[1] / MM - 0.5)
    cv2.circle(canvas, (int(round(centre[0] * 16)), int(round(centre[1] * 16))), 24 * 16,
               (20, 20, 220), -1, lineType=cv2.LINE_AA, shift=4)
    return canvas, board


def camera_view(canvas, tilt):
    """Return the canvas seen by an oblique camera (a known homography), 1280 x 960."""
    h, w = canvas.shape[:2]
    src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    dst = np.float32([[180 + tilt, 150], [1100 - tilt, 130], [1240, 900], [40, 880]])
    m = cv2.getPerspectiveTransform(src, dst)
    return cv2.warpPerspective(canvas, m, (1280, 960), flags=cv2.INTER_LINEAR,
                               borderValue=(90, 90, 90))


@pytest.mark.parametrize('dot, tilt', [((0.31, 0.17), 120), ((0.15, 0.29), 60),
                                       ((0.45, 0.12), 0)])
def test_the_object_is_found_on_the_table_within_2_mm(dot, tilt, tmp_path):
    canvas, board = table_scene(dot)
    image = camera_view(canvas, tilt)
    plane = TablePlane.calibrate(image, board)
    u, v = red_dot(image)
    x, y = plane.to_table(u, v)
    assert math.hypot(x - dot[0], y - dot[1]) < 2e-3, (x, y, dot)
    plane.save(tmp_path / 'h.json')
    assert np.allclose(TablePlane.load(tmp_path / 'h.json').homography, plane.homography)


def test_no_red_dot_and_too_few_markers_are_reported():
    canvas, board = table_scene((0.3, 0.2))
    image = camera_view(canvas, 60)
    assert red_dot(np.full((100, 100, 3), 200, np.uint8)) is None
    with pytest.raises(ValueError, match='needs 2 board markers'):
        TablePlane.calibrate(np.full_like(image, 200), board)


K = Intrinsics(900.0, 900.0, 640.0, 480.0)


def rot(axis, angle):
    return cv2.Rodrigues(np.asarray(axis, float) * angle)[0]


def render_marker(r, t, size_m=0.08):
    """Render marker 7 at pose (R, t) in the camera frame through K (1280 x 960)."""
    return render_markers([(7, r, t, size_m)], K.matrix, (1280, 960))


@pytest.mark.parametrize('opening_deg', [0.0, 12.0, 25.0, 33.0])
def test_the_door_marker_pose_and_angle_within_2_mm_and_1_degree(opening_deg):
    hinge = np.array([0.0, 1.0, 0.0])                       # vertical in the camera frame
    shut = rot([1, 0, 0], math.pi) @ rot([0, 1, 0], 0.2)     # facing the camera, turned
    t_shut = np.array([0.04, -0.03, 0.45])
    r_open = rot(hinge, math.radians(opening_deg)) @ shut
    t_open = t_shut + np.array([0.01, 0.0, 0.02]) * opening_deg / 30
    est_shut = marker_pose(render_marker(shut, t_shut), K, 7, 0.08)
    est_open = marker_pose(render_marker(r_open, t_open), K, 7, 0.08)
    assert est_shut is not None and est_open is not None
    for (r_est, t_est), (r_true, t_true) in ((est_shut, (shut, t_shut)),
                                             (est_open, (r_open, t_open))):
        assert np.linalg.norm(t_est - t_true) < 2e-3
        err = np.linalg.norm(cv2.Rodrigues(r_est @ r_true.T)[0])
        assert math.degrees(err) < 1.0
    angle = door_angle(est_open[0], est_shut[0], hinge)
    assert abs(math.degrees(angle) - opening_deg) < 1.0
    assert marker_pose(render_marker(shut, t_shut), K, 8, 0.08) is None     # another id


def test_tracking_is_lost_after_more_than_three_missed_frames():
    t = Tracking()
    t.update((1.0, 2.0))
    for _ in range(3):
        t.update(None)
    assert not t.lost
    t.update(None)
    assert t.lost and t.last == (1.0, 2.0)
    t.update((1.0, 2.5))
    assert not t.lost


def test_image_files_are_a_camera_source(tmp_path):
    canvas, _ = table_scene((0.3, 0.2))
    cv2.imwrite(str(tmp_path / 'a.png'), canvas)
    (tmp_path / 'b.png').write_text('not an image')
    source = ImageFiles([tmp_path / 'a.png', tmp_path / 'b.png'])
    image, stamp = source.read()
    assert image.shape == canvas.shape and stamp > 0
    with pytest.raises(IOError, match='not an image'):
        source.read()
    with pytest.raises(IOError, match='no more'):
        source.read()


def test_the_calibration_command_writes_a_homography_that_finds_the_object(tmp_path):
    import yaml
    from lifespan_sim.hardware.calibrate import main
    canvas, board = table_scene((0.31, 0.17))
    image = camera_view(canvas, 100)
    cv2.imwrite(str(tmp_path / 'board.png'), image)
    (tmp_path / 'board.yaml').write_text(yaml.safe_dump(
        {k: [list(c) for c in v] for k, v in board.items()}))
    out = tmp_path / 'table.json'
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'board.yaml'),
                 '--out', str(out)]) == 0
    x, y = TablePlane.load(out).to_table(*red_dot(image))
    assert math.hypot(x - 0.31, y - 0.17) < 2e-3
    (tmp_path / 'bad.yaml').write_text('0: [[0, 0], [1, 0]]\n')
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'bad.yaml'),
                 '--out', str(tmp_path / 'x.json')]) == 2
    # One corner measured 10 mm off (a whole marker off would be absorbed: 4 markers fix a
    # homography; see the checklist).
    wrong = {k: [list(c) for c in v] for k, v in board.items()}
    wrong[0][2] = [wrong[0][2][0] + 0.01, wrong[0][2][1]]
    (tmp_path / 'wrong.yaml').write_text(yaml.safe_dump(wrong))
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'wrong.yaml'),
                 '--out', str(tmp_path / 'y.json')]) == 2
    assert not (tmp_path / 'y.json').exists()
