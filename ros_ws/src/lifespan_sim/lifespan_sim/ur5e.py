"""
A UR5e URDF written from Universal Robots' published DH parameters.

Standard DH (UR5e): d1 0.1625, a2 -0.425, a3 -0.3922, d4 0.1333, d5 0.0997, d6 0.0996 m,
alpha = (pi/2, 0, 0, pi/2, -pi/2, 0). The chain is T = prod_i Rz(q_i) M_i with
M_i = Tz(d_i) Tx(a_i) Rx(alpha_i): joint i has axis z and, as its origin, the fixed M of
the row before it, and a fixed joint M_6 leads to the flange. Joint limits, speeds and
torques are UR's (all joints +-2 pi, the elbow +-pi; 180 deg/s; 150 / 28 N m); link masses
are UR's published ones; collision shapes are simple cylinders along each link. The joint
between ``wrist_3_link`` and ``flange`` carries the force/torque sensor.
"""

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
MASS_KG = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)
LIMIT_RAD = (2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi)
VELOCITY_RAD_S = (math.pi,) * 6
EFFORT_NM = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
          'wrist_2_joint', 'wrist_3_joint')
LINKS = ('shoulder_link', 'upper_arm_link', 'forearm_link', 'wrist_1_link', 'wrist_2_link',
         'wrist_3_link')
LINK_RADIUS_M = (0.06, 0.054, 0.043, 0.04, 0.04, 0.035)


def dh_matrix(i: int, q: float) -> np.ndarray:
    """Homogeneous transform of DH row i at joint angle q: Rz(q) Tz(d) Tx(a) Rx(alpha)."""
    ct, st = math.cos(q), math.sin(q)
    ca, sa = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    return np.array([[ct, -st * ca, st * sa, A[i] * ct],
                     [st, ct * ca, -ct * sa, A[i] * st],
                     [0.0, sa, ca, D[i]],
                     [0.0, 0.0, 0.0, 1.0]])


def forward_kinematics(q: Sequence[float]) -> np.ndarray:
    """Base-to-flange transform (4x4) by the DH table: the reference the URDF must match."""
    t = np.eye(4)
    for i, qi in enumerate(q):
        t = t @ dh_matrix(i, qi)
    return t


def _rpy(r: np.ndarray) -> Tuple[float, float, float]:
    """Return the URDF roll-pitch-yaw (fixed axes x, y, z) of a rotation matrix."""
    pitch = math.asin(-max(-1.0, min(1.0, r[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:
        roll, yaw = math.atan2(-r[1, 2], r[1, 1]), 0.0
    return roll, pitch, yaw


def _origin(t: np.ndarray) -> str:
    xyz = ' '.join('%.9g' % v for v in t[:3, 3])
    rpy = ' '.join('%.9g' % v for v in _rpy(t[:3, :3]))
    return '<origin xyz="%s" rpy="%s"/>' % (xyz, rpy)


def _fixed(i: int) -> np.ndarray:
    """Return M_i = Tz(d_i) Tx(a_i) Rx(alpha_i), the DH row at q = 0."""
    return dh_matrix(i, 0.0)


def _link(name: str, mass: float, length_vec: np.ndarray, radius: float) -> str:
    """Write a link with a cylinder from its origin along ``length_vec`` (own frame)."""
    length = float(np.linalg.norm(length_vec))
    if length < 1e-6:
        length_vec, length = np.array([0.0, 0.0, 2 * radius]), 2 * radius
    z = length_vec / length
    # Rotation taking the cylinder's z axis onto the link direction.
    axis = np.cross([0.0, 0.0, 1.0], z)
    s, c = float(np.linalg.norm(axis)), float(z[2])
    if s < 1e-9:
        rot = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / s
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + s * kx + (1 - c) * kx @ kx
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = 0.5 * length_vec
    inertia = mass * (3 * radius ** 2 + length ** 2) / 12.0
    geom = '<geometry><cylinder radius="%.4g" length="%.6g"/></geometry>' % (radius, length)
    return ('  <link name="%s">\n'
            '    <inertial>%s<mass value="%.6g"/>'
            '<inertia ixx="%.6g" ixy="0" ixz="0" iyy="%.6g" iyz="0" izz="%.6g"/></inertial>\n'
            '    <visual>%s%s</visual>\n'
            '    <collision>%s%s</collision>\n'
            '  </link>\n' % (name, _origin(t), mass, inertia, inertia,
                             0.5 * mass * radius ** 2, _origin(t), geom, _origin(t), geom))


def urdf() -> str:
    """Return the UR5e URDF text (``base_link`` at the base, ``flange`` at the flange)."""
    parts: List[str] = ['<?xml version="1.0"?>\n<robot name="ur5e">\n',
                        '  <link name="base_link">\n'
                        '    <inertial><origin xyz="0 0 0.04"/><mass value="4.0"/>'
                        '<inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" '
                        'izz="0.0072"/></inertial>\n'
                        '    <collision><origin xyz="0 0 0.04"/><geometry>'
                        '<cylinder radius="0.075" length="0.08"/></geometry></collision>\n'
                        '  </link>\n']
    parent = 'base_link'
    for i in range(6):
        # Link i's geometry runs from its joint to the next joint's origin (M_i).
        parts.append(_link(LINKS[i], MASS_KG[i], _fixed(i)[:3, 3], LINK_RADIUS_M[i]))
        origin = np.eye(4) if i == 0 else _fixed(i - 1)
        parts.append('  <joint name="%s" type="revolute">\n'
                     '    <parent link="%s"/><child link="%s"/>\n'
                     '    %s\n    <axis xyz="0 0 1"/>\n'
                     '    <limit lower="%.9g" upper="%.9g" velocity="%.9g" effort="%.9g"/>\n'
                     '  </joint>\n' % (JOINTS[i], parent, LINKS[i], _origin(origin),
                                       -LIMIT_RAD[i], LIMIT_RAD[i], VELOCITY_RAD_S[i],
                                       EFFORT_NM[i]))
        parent = LINKS[i]
    parts.append('  <link name="flange">\n'
                 '    <inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" '
                 'iyy="1e-6" iyz="0" izz="1e-6"/></inertial>\n  </link>\n')
    parts.append('  <joint name="flange_ft_joint" type="fixed">\n'
                 '    <parent link="wrist_3_link"/><child link="flange"/>\n    %s\n'
                 '  </joint>\n' % _origin(_fixed(5)))
    parts.append('</robot>\n')
    return ''.join(parts)


def _rotation_error(r_target: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Return the rotation vector (axis * angle) taking ``r`` onto ``r_target``."""
    e = r_target @ r.T
    cos = max(-1.0, min(1.0, 0.5 * (np.trace(e) - 1.0)))
    vee = 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
    angle = math.acos(cos)
    if angle < 1e-9:
        return vee
    if math.pi - angle < 1e-6:      # half-turn: the axis from the symmetric part
        axis = np.sqrt(np.maximum(np.diag(e) + 1.0, 0.0) / 2.0)
        return axis * angle
    return vee * (angle / math.sin(angle))


def _inverse(t: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def _turn(a: float) -> float:
    """Return ``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _solutions(t: np.ndarray, rest: Optional[np.ndarray], max_move: float):
    """
    Yield the closed-form solutions of flange pose ``t``, nearest branches first.

    With ``rest``, each branch pair is tried in order of its joint's distance to ``rest``
    and a branch whose joint is more than ``max_move`` away (in whole turns) is skipped,
    so following a path usually costs one branch per level.
    """
    def ordered(values, j):
        if rest is None:
            return values
        near = sorted(values, key=lambda v: abs(_turn(v - rest[j])))
        return [v for v in near if abs(_turn(v - rest[j])) <= max_move]

    d4, d6, a2, a3 = D[3], D[5], A[1], A[2]
    wrist = t[:3, 3] - d6 * t[:3, 2]
    reach = math.hypot(wrist[0], wrist[1])
    if reach < abs(d4):
        return
    phi1, phi2 = math.atan2(wrist[1], wrist[0]), math.acos(d4 / reach)
    x0, y0 = t[0, :3], t[1, :3]             # the base's x and y axes in the flange frame
    for q1 in ordered([phi1 + phi2 + math.pi / 2, phi1 - phi2 + math.pi / 2], 0):
        c1, s1 = math.cos(q1), math.sin(q1)
        c5 = (t[0, 3] * s1 - t[1, 3] * c1 - d4) / d6
        if abs(c5) > 1.0 + 1e-12:
            continue
        acos5 = math.acos(max(-1.0, min(1.0, c5)))
        for q5 in ordered([acos5, -acos5], 4):
            s5 = math.sin(q5)
            q6 = 0.0
            if abs(s5) >= 1e-12:
                q6 = math.atan2((-x0[1] * s1 + y0[1] * c1) / s5, (x0[0] * s1 - y0[0] * c1) / s5)
            if rest is not None and abs(_turn(q6 - rest[5])) > max_move:
                continue
            t14 = _inverse(dh_matrix(0, q1)) @ t @ _inverse(dh_matrix(4, q5) @ dh_matrix(5, q6))
            x, y = t14[0, 3], t14[1, 3]
            c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            if abs(c3) > 1.0 + 1e-12:
                continue
            phi = math.atan2(t14[1, 0], t14[0, 0])     # q2 + q3 + q4
            acos3 = math.acos(max(-1.0, min(1.0, c3)))
            for q3 in ordered([acos3, -acos3], 2):
                q2 = math.atan2(y, x) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                yield (q1, q2, q3, phi - q2 - q3, q5, q6)


def analytic_ik(target: np.ndarray, tip: np.ndarray = np.eye(4)) -> np.ndarray:
    """
    Every closed-form inverse kinematics solution of the DH chain (up to 8 rows of 6).

    The UR geometry's closed form (Hawkins, "Analytic inverse kinematics for the Universal
    Robots UR-5/UR-10 arms", 2013): the wrist centre fixes q1 (two branches), the flange's
    offset q5 (two), the flange axes q6, and the planar 2-link arm q2, q3 (two) and q4.
    Angles are in (-pi, pi] except q4 (any); an unreachable ``target`` gives no rows. At a
    wrist singularity (sin q5 = 0) q6 is set to 0: the chain then has a free rotation.
    """
    return np.array(list(_solutions(target @ _inverse(tip), None, math.inf))).reshape(-1, 6)


def nearest_ik(target: np.ndarray, rest: Sequence[float], tip: np.ndarray = np.eye(4),
               limits: Optional[Tuple[np.ndarray, np.ndarray]] = None,
               max_move_rad: float = 0.5) -> Optional[np.ndarray]:
    """
    Return the closed-form solution nearest to ``rest`` (joint by joint, turns unwrapped).

    The branches are searched nearest first (see :func:`_solutions`); each solution's
    angles are moved by whole turns to lie nearest ``rest``, then into ``limits`` (default:
    UR's, :data:`LIMIT_RAD`) where a turn allows, and the first with every joint within
    ``max_move_rad`` of ``rest`` is returned. None when there is none: like
    :func:`solve_ik`, this follows a path from a nearby configuration, and leaves a far
    one (another branch, e.g. at a reset) or an unreachable target to the caller.
    """
    rest = np.asarray(rest, dtype=float)
    low, high = limits if limits is not None else (-np.asarray(LIMIT_RAD),
                                                   np.asarray(LIMIT_RAD))
    for q in _solutions(target @ _inverse(tip), rest, max_move_rad):
        q = rest + (np.asarray(q) - rest + math.pi) % (2.0 * math.pi) - math.pi
        q = np.where(q > high, q - 2.0 * math.pi, np.where(q < low, q + 2.0 * math.pi, q))
        if np.all(q <= high) and np.all(q >= low) and np.max(np.abs(q - rest)) <= max_move_rad:
            return q
    return None


def solve_ik(target: np.ndarray, q_start: Sequence[float], tip: np.ndarray = np.eye(4),
             max_iterations: int = 30, tolerance: float = 1e-7,
             damping: float = 1e-6) -> Tuple[np.ndarray, bool]:
    """
    Damped Newton inverse kinematics by the DH table, from a nearby start.

    ``target`` is the base-frame pose (4x4) of the frame ``tip`` (a fixed flange-to-frame
    transform, e.g. a tool holder). Returns ``(q, converged)``; converged means the norm of
    the stacked position (m) and rotation (rad) errors is below ``tolerance``. With the
    start at the previous way-point a few iterations suffice.
    """
    q = np.array(q_start, dtype=float)
    for _ in range(max_iterations):
        frames = [np.eye(4)]
        for i in range(6):
            frames.append(frames[-1] @ dh_matrix(i, q[i]))
        end = frames[-1] @ tip
        err = np.concatenate([target[:3, 3] - end[:3, 3],
                              _rotation_error(target[:3, :3], end[:3, :3])])
        if float(err @ err) < tolerance * tolerance:
            return q, True
        jac = np.empty((6, 6))
        for i in range(6):
            z, r = frames[i][:3, 2], end[:3, 3] - frames[i][:3, 3]
            jac[:3, i] = (z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2],
                          z[0] * r[1] - z[1] * r[0])
            jac[3:, i] = z
        q = q + np.linalg.solve(jac.T @ jac + damping * np.eye(6), jac.T @ err)
    return q, False
