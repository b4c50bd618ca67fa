"""
``lifespan-calibrate``: fit and save the table homography from an ArUco board.

The board file (YAML) maps marker ids to their corners TL, TR, BR, BL on the table, in
the robot's base frame (m): ``{0: [[x, y], [x, y], [x, y], [x, y]], 1: ...}``. The image
comes from a file (``--image``) or the RealSense (``--realsense``). The homography is
written to ``--out`` (JSON, atomically); the residual over the board's own corners is
printed in mm, and the fit is refused above ``--max-residual-mm``.
"""

import argparse
import sys

import numpy as np
import yaml


def read_board(path) -> dict:
    """Return {id: (4, 2) corners} from a board YAML file; ValueError if malformed."""
    with open(path) as fh:
        data = yaml.safe_load(fh)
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
    errors = [np.hypot(*(np.asarray(plane.to_table(*px)) - xy))
              for i in sorted(set(found) & set(board))
              for px, xy in zip(found[i], board[i])]
    return 1e3 * float(max(errors))


def main(argv=None) -> int:
    """Command-line entry (``lifespan-calibrate``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--image', help='an image file of the board')
    source.add_argument('--realsense', action='store_true', help='one RealSense frame')
    parser.add_argument('--board', required=True, help='board YAML (ids to table corners)')
    parser.add_argument('--out', required=True, help='homography JSON to write')
    parser.add_argument('--max-residual-mm', type=float, default=2.0)
    args = parser.parse_args(argv)
    import cv2
    from lifespan_sim.hardware.perception import RealSenseColor, TablePlane
    try:
        board = read_board(args.board)
        if args.image:
            image = cv2.imread(args.image, cv2.IMREAD_COLOR)
            if image is None:
                raise ValueError('%s is not an image' % args.image)
        else:
            camera = RealSenseColor()
            try:
                image, _ = camera.read()
            finally:
                camera.close()
        plane = TablePlane.calibrate(image, board)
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


if __name__ == '__main__':
    sys.exit(main())
