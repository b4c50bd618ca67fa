"""
``lifespan-calibrate``: fit and save the table homography, or the door's markers.

Object-Moving (default): the board file (YAML) maps marker ids to their corners TL, TR,
BR, BL on the table, in the robot's base frame (m): ``{0: [[x, y], [x, y], [x, y], [x,
y]], 1: ...}``. The image comes from a file (``--image``) or the RealSense
(``--realsense``). The red dot sits on top of the object: the calibration maps pixels to
the plane ``--dot-height-m`` above the table (default: the task's object height, 0.10 m),
which needs the camera's intrinsics (the RealSense's, or ``--intrinsics
fx,fy,cx,cy[,k1,k2,p1,p2[,k3]]``); their distortion coefficients undistort every pixel.
``--dot-height-m 0`` (a dot on the table) works without intrinsics. The calibration is
written to ``--out`` (JSON, atomically); the residual over the board's own corners is
printed in mm, and the fit is refused above ``--max-residual-mm``.

Door-Opening (``--door``): three views of the door's two markers (door panel and lever),
the door shut, the door opened by hand by more than 5 deg, and the handle pressed down
with the door shut (``--shut``, ``--opened``, ``--pressed`` files with ``--intrinsics``,
or ``--realsense``, which asks the operator to set each state and press Enter), and the
TCP pose of the ready-to-open pose (``--ready-pose``, or read from the robot with
``--robot-ip``). The result (:class:`~lifespan_sim.hardware.door.DoorCalibration`) is
``hardware_node``'s ``calibration_file`` for ``task:=door_opening``.
"""

import argparse
import sys

from lifespan_tools.cli import command
from lifespan_tools.yaml_io import yaml_problem
import numpy as np
import yaml


def read_board(path) -> dict:
    """Return {id: (4, 2) corners} from a board YAML file; ValueError if malformed."""
    with open(path) as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError('%s: %s' % (path, yaml_problem(exc))) from exc
    if not isinstance(data, dict) or not data:
        raise ValueError('%s: a board is a mapping of marker ids to 4 corners' % path)
    board = {}
    for key, corners in data.items():
        c = np.asarray(corners, dtype=float)
        if c.shape != (4, 2) or not np.all(np.isfinite(c)):
            raise ValueError('%s: marker %r needs 4 finite [x, y] corners' % (path, key))
        board[int(key)] = c
    return board


def residual_mm(plane, image, board) -> float:
    """Return the largest distance (mm) between the board's corners and their mapping."""
    from lifespan_sim.hardware.perception import detect
    found = detect(image)
    errors = [np.hypot(*(np.asarray(plane.to_table_plane(*px)) - xy))
              for i in sorted(set(found) & set(board))
              for px, xy in zip(found[i], board[i])]
    return 1e3 * float(max(errors))


def build_parser() -> argparse.ArgumentParser:
    """Return ``lifespan-calibrate``'s options (the table's, and the door's group)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--image', help='an image file of the board')
    source.add_argument('--realsense', action='store_true', help='RealSense frames')
    source.add_argument('--shut', help='--door: an image of the door shut')
    parser.add_argument('--board', help='board YAML (ids to table corners)')
    parser.add_argument('--out', required=True, help='JSON file to write')
    parser.add_argument('--max-residual-mm', type=float, default=2.0)
    door = parser.add_argument_group('Door-Opening (--door)')
    door.add_argument('--door', action='store_true', help="calibrate the door's markers")
    door.add_argument('--opened', help='an image with the door opened by more than 5 deg')
    door.add_argument('--pressed', help='an image with the handle pressed, the door shut')
    parser.add_argument('--intrinsics', help='fx,fy,cx,cy[,k1,k2,p1,p2[,k3]] of the image '
                        'files (px; OpenCV distortion coefficients)')
    parser.add_argument('--dot-height-m', type=float, default=None,
                        help="the dot's height above the table (default: the task's object "
                             'height)')
    door.add_argument('--ready-pose', help='x,y,z,rx,ry,rz: the TCP in the ready pose')
    door.add_argument('--robot-ip', help='read the ready pose from the robot instead')
    door.add_argument('--door-marker', type=int, default=10)
    door.add_argument('--handle-marker', type=int, default=11)
    door.add_argument('--marker-size-m', type=float, default=0.06)
    return parser


@command('lifespan-calibrate')
def main(argv=None) -> int:
    """Command-line entry (``lifespan-calibrate``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.door:
        return calibrate_door(args)
    if not args.board or args.shut:
        parser.error('the table homography needs --board and --image or --realsense')
    import cv2
    from lifespan_sim.hardware.perception import RealSenseColor, TablePlane
    try:
        board = read_board(args.board)
        intrinsics = parse_intrinsics(args.intrinsics) if args.intrinsics else None
        if args.image:
            image = cv2.imread(args.image, cv2.IMREAD_COLOR)
            if image is None:
                raise ValueError('%s is not an image' % args.image)
        else:
            camera = RealSenseColor()
            try:
                image, _ = camera.read()
                intrinsics = intrinsics or camera.intrinsics
            finally:
                camera.close()
        height = args.dot_height_m
        if height is None:
            from lifespan_sim.object_moving import ObjectMovingConfig
            height = ObjectMovingConfig().object_height_m
            if intrinsics is None:
                raise ValueError('the dot on the object is %.2f m above the table: give '
                                 '--intrinsics (or --dot-height-m 0 for a dot on the '
                                 'table)' % height)
        plane = TablePlane.calibrate(image, board, intrinsics=intrinsics,
                                     dot_height_m=height)
        worst = residual_mm(plane, image, board)
        if worst > args.max_residual_mm:
            raise ValueError('the fit is off by up to %.2f mm on the board (limit %.2f): '
                             'check the board file and the camera' % (worst,
                                                                      args.max_residual_mm))
        plane.save(args.out)
    except (OSError, ValueError, RuntimeError) as exc:
        print('lifespan-calibrate: %s' % exc, file=sys.stderr)
        return 2
    print('saved %s (largest residual on the board %.2f mm)' % (args.out, worst))
    return 0


def _numbers(text: str, n: int, what: str) -> list:
    values = [float(v) for v in text.split(',')]
    if len(values) != n or not all(np.isfinite(values)):
        raise ValueError('%s needs %d finite numbers separated by commas' % (what, n))
    return values


def parse_intrinsics(text: str):
    """Return the Intrinsics of ``fx,fy,cx,cy[,k1,k2,p1,p2[,k3]]``; ValueError if malformed."""
    from lifespan_sim.hardware.perception import Intrinsics
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        values = []
    if len(values) not in (4, 8, 9) or not all(np.isfinite(values)) or \
            values[0] <= 0 or values[1] <= 0:
        raise ValueError('--intrinsics needs fx,fy,cx,cy (fx, fy > 0), optionally followed by '
                         'k1,k2,p1,p2 or k1,k2,p1,p2,k3 (OpenCV), got %r' % text)
    dist = tuple(values[4:]) + (0.0,) * (9 - max(len(values), 4))
    return Intrinsics(*values[:4], dist[:5])


def calibrate_door(args) -> int:
    """Fit and save a DoorCalibration (see the module docstring); return an exit code."""
    import cv2
    from lifespan_sim.hardware.door import DoorCalibration
    from lifespan_sim.hardware.perception import RealSenseColor
    try:
        if args.realsense:
            camera = RealSenseColor()
            try:
                images = []
                for state in ('shut', 'opened by hand by 10-30 deg',
                              'shut, with the handle pressed down by hand'):
                    input('set the door %s, then press Enter ' % state)
                    images.append(camera.read()[0])
                intrinsics = camera.intrinsics
            finally:
                camera.close()
        else:
            if not (args.opened and args.pressed and args.intrinsics):
                raise ValueError('--door with --shut needs --opened, --pressed and '
                                 '--intrinsics')
            images = []
            for path in (args.shut, args.opened, args.pressed):
                image = cv2.imread(path, cv2.IMREAD_COLOR)
                if image is None:
                    raise ValueError('%s is not an image' % path)
                images.append(image)
            intrinsics = parse_intrinsics(args.intrinsics)
        if args.robot_ip:
            import rtde_receive
            ready = rtde_receive.RTDEReceiveInterface(args.robot_ip).getActualTCPPose()
        elif args.ready_pose:
            ready = _numbers(args.ready_pose, 6, '--ready-pose')
        else:
            raise ValueError('give --ready-pose or --robot-ip')
        calibration = DoorCalibration.calibrate(
            *images, ready, intrinsics, args.door_marker, args.handle_marker,
            args.marker_size_m, args.marker_size_m)
        calibration.save(args.out)
    except (OSError, ValueError, RuntimeError) as exc:
        print('lifespan-calibrate: %s' % exc, file=sys.stderr)
        return 2
    print('saved %s (hinge axis %s, handle axis %s in the camera frame)' % (
        args.out, np.round(calibration.hinge_axis, 3), np.round(calibration.handle_axis, 3)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
