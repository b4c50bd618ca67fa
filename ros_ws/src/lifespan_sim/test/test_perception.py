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
    # The dot of this flat scene lies on the table; without intrinsics the default (the
    # object's top, 0.10 m) cannot be mapped and is refused.
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'board.yaml'),
                 '--out', str(out)]) == 2
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'board.yaml'),
                 '--out', str(out), '--dot-height-m', '0']) == 0
    x, y = TablePlane.load(out).to_table(*red_dot(image))
    assert math.hypot(x - 0.31, y - 0.17) < 2e-3
    (tmp_path / 'bad.yaml').write_text('0: [[0, 0], [1, 0]]\n')
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'bad.yaml'),
                 '--out', str(tmp_path / 'x.json'), '--dot-height-m', '0']) == 2
    # One corner measured 10 mm off (a whole marker off would be absorbed: 4 markers fix a
    # homography; see the checklist).
    wrong = {k: [list(c) for c in v] for k, v in board.items()}
    wrong[0][2] = [wrong[0][2][0] + 0.01, wrong[0][2][1]]
    (tmp_path / 'wrong.yaml').write_text(yaml.safe_dump(wrong))
    assert main(['--image', str(tmp_path / 'board.png'), '--board', str(tmp_path / 'wrong.yaml'),
                 '--out', str(tmp_path / 'y.json'), '--dot-height-m', '0']) == 2
    assert not (tmp_path / 'y.json').exists()


LENS = (-0.1, 0.0, 0.0, 0.0, 0.0)          # k1 = -0.1: a barrel lens


@pytest.mark.parametrize('dot', [(0.44, 0.0), (0.30, 0.12), (0.60, -0.10), (0.20, -0.15)])
def test_the_dot_on_the_objects_top_through_a_lens_is_found_within_3_mm(dot):
    from lifespan_sim.hardware.synthetic import ObliqueTable
    scene = ObliqueTable(dot_xy=dot, dot_height_m=0.10, distortion=LENS)
    image = scene.render()
    k = scene.K
    lens = Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], LENS)
    plane = TablePlane.calibrate(image, scene.board, intrinsics=lens, dot_height_m=0.10)
    x, y = plane.to_table(*red_dot(image))
    assert math.hypot(x - dot[0], y - dot[1]) <= 3e-3
    # The table's own homography puts the dot where its ray meets the table: far off.
    naive = TablePlane.calibrate(image, scene.board)
    assert math.hypot(*(np.subtract(naive.to_table(*red_dot(image)), dot))) > 0.05


def test_undistortion_lowers_the_board_residual_of_a_lens():
    from lifespan_sim.hardware.calibrate import residual_mm
    from lifespan_sim.hardware.synthetic import ObliqueTable
    scene = ObliqueTable(distortion=(-0.3, 0.0, 0.0, 0.0, 0.0), eye=(0.40, -0.30, 0.38))
    image = scene.render()
    k = scene.K
    lens = Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], (-0.3, 0.0, 0.0, 0.0, 0.0))
    raw = residual_mm(TablePlane.calibrate(image, scene.board), image, scene.board)
    fixed = residual_mm(TablePlane.calibrate(image, scene.board, intrinsics=lens), image,
                        scene.board)
    assert fixed < 0.5 < raw


def test_the_door_through_a_lens_within_1_5_degrees():
    from lifespan_sim.hardware.door import DoorCalibration, sim_ready_yz
    from lifespan_sim.hardware.synthetic import SyntheticDoor
    y, z = sim_ready_yz('tool1')
    door = SyntheticDoor((0.50, y, z, 0.0, math.pi / 2, 0.0))
    door.distortion = LENS
    shut = door.render()
    door.door = math.radians(25.0)
    opened = door.render()
    door.door, door.handle = 0.0, math.radians(30.0)
    pressed = door.render()
    k = door.K
    cal = DoorCalibration.calibrate(shut, opened, pressed, door.ready,
                                    Intrinsics(k[0, 0], k[1, 1], k[0, 2], k[1, 2], LENS),
                                    door.DOOR_ID, door.HANDLE_ID, door.marker_m, door.marker_m)
    for handle_deg, door_deg in ((0, 0), (20, 5), (40, 30), (0, 25), (45, 35)):
        door.handle, door.door = math.radians(handle_deg), math.radians(door_deg)
        handle, opening = cal.angles(door.render())
        assert abs(math.degrees(handle) - handle_deg) < 1.5
        assert abs(math.degrees(opening) - door_deg) < 1.5


def test_a_table_calibration_keeps_its_lens_and_height(tmp_path):
    lens = Intrinsics(900.0, 900.0, 640.0, 480.0, LENS)
    plane = TablePlane(np.eye(3), lens, 0.10)
    plane.save(tmp_path / 't.json')
    again = TablePlane.load(tmp_path / 't.json')
    assert again.intrinsics == lens and again.dot_height_m == 0.10
    (tmp_path / 'old.json').write_text('{"homography": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}')
    old = TablePlane.load(tmp_path / 'old.json')
    assert old.intrinsics is None and old.dot_height_m == 0.0
    with pytest.raises(ValueError, match='needs the camera intrinsics'):
        TablePlane(np.eye(3), None, 0.10)
    with pytest.raises(ValueError, match='dot_height_m'):
        TablePlane(np.eye(3), lens, -0.1)
    (tmp_path / 'bad.json').write_text('{"intrinsics": [1]}')
    with pytest.raises(ValueError, match='not a table calibration'):
        TablePlane.load(tmp_path / 'bad.json')


def test_intrinsics_on_the_command_line_take_distortion():
    from lifespan_sim.hardware.calibrate import parse_intrinsics
    assert parse_intrinsics('600,600,320,240').distortion == (0.0,) * 5
    assert parse_intrinsics('600,600,320,240,-0.1,0.01,0,0').distortion == \
        (-0.1, 0.01, 0.0, 0.0, 0.0)
    assert parse_intrinsics('600,600,320,240,-0.1,0.01,0,0,0.002').distortion[4] == 0.002
    for bad in ('600,600,320', '600,600,320,240,-0.1', '0,600,320,240', 'a,b,c,d'):
        with pytest.raises(ValueError, match='--intrinsics'):
            parse_intrinsics(bad)


def test_the_realsense_distortion_model_is_honoured():
    from types import SimpleNamespace
    from lifespan_sim.hardware.perception import realsense_intrinsics
    rs = SimpleNamespace(distortion=SimpleNamespace(
        none=0, modified_brown_conrady=1, inverse_brown_conrady=2, ftheta=3,
        brown_conrady=4, kannala_brandt4=5))

    def intr(model, coeffs):
        return SimpleNamespace(fx=600.0, fy=601.0, ppx=320.0, ppy=240.0, model=model,
                               coeffs=coeffs)
    assert realsense_intrinsics(intr(4, [-0.1, 0.02, 0, 0, 0.001]), rs).distortion == \
        (-0.1, 0.02, 0.0, 0.0, 0.001)
    assert realsense_intrinsics(intr(2, [0.0] * 5), rs).distortion == (0.0,) * 5
    with pytest.raises(ValueError, match='not OpenCV'):
        realsense_intrinsics(intr(2, [-0.05, 0, 0, 0, 0]), rs)
    with pytest.raises(ValueError, match='not OpenCV'):
        realsense_intrinsics(intr(5, [0.1, 0, 0, 0, 0]), rs)
