"""Object-Moving in pybullet: kinematics, gymnasium API, determinism and contact loads."""

import math

from lifespan_sim.object_moving import FIXED, ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.ur5e import forward_kinematics, JOINTS, urdf
from lifespan_tools.tool import load_tool
import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient
import pytest


def test_urdf_matches_the_dh_table(tmp_path, rng):
    path = tmp_path / 'ur5e.urdf'
    path.write_text(urdf())
    c = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        body = c.loadURDF(str(path), useFixedBase=True)
        names = [c.getJointInfo(body, j)[1].decode() for j in range(c.getNumJoints(body))]
        joints = [names.index(n) for n in JOINTS]
        flange = names.index('flange_ft_joint')
        for _ in range(50):
            q = rng.uniform(-math.pi, math.pi, 6)
            for j, qi in zip(joints, q):
                c.resetJointState(body, j, qi)
            state = c.getLinkState(body, flange, computeForwardKinematics=True)
            rot = np.array(c.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            ref = forward_kinematics(q)
            assert np.allclose(state[4], ref[:3, 3], atol=1e-6)
            assert np.allclose(rot, ref[:3, :3], atol=1e-6)
        # Reach at the published straight-arm pose: |a2| + |a3| + ... along x.
        assert forward_kinematics(np.zeros(6))[0, 3] == pytest.approx(-0.8172, abs=1e-4)
    finally:
        c.disconnect()


@pytest.fixture
def env():
    e = ObjectMovingEnv(ObjectMovingConfig(randomization=FIXED))
    yield e
    e.close()


def test_same_seed_same_trajectory():
    runs = []
    for _ in range(2):
        e = ObjectMovingEnv()
        try:
            obs, info = e.reset(seed=123)
            traj = [obs]
            for k in range(6):
                obs, *_ = e.step([1.0, 0.3 * (-1) ** k])
                traj.append(obs)
            runs.append((np.array(traj), info['params'], e.load_history()))
        finally:
            e.close()
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2].force, runs[1][2].force)


def test_straight_push_against_sliding_friction(env):
    """Pushing the 2 kg cylinder at constant speed: force ~ mu m g, on the front face."""
    env.reset(seed=0)
    forces, points = [], []
    for step in range(12):
        _, _, terminated, _, info = env.step([1.0, 0.0])
        if terminated:
            break
        if step >= 2:      # past the first contact, steady sliding
            loads = info['loads']
            for i in range(loads.n_samples):
                p, f = loads.loads_of(i)
                if len(p):
                    forces.append(f.sum(axis=0))
                    points.append(p)
    mean = np.mean(forces, axis=0)
    mu_m_g = FIXED.floor_friction[0] * FIXED.object_mass_kg[0] * 9.81
    # In the tool frame the push is along -y (the object pushes back on the front face).
    assert mean[1] == pytest.approx(-mu_m_g, rel=0.15)
    assert abs(mean[0]) < 0.1 * mu_m_g
    pts = np.vstack(points)
    front = load_tool('tool1').solid.bounds[3]
    assert np.all(np.abs(pts[:, 1] - front) < 0.003)
    assert np.all(np.abs(pts[:, 2]) <= 0.5 * 0.006 + 1e-3)


def test_newton_ik_reaches_poses_near_the_start(rng):
    from lifespan_sim.ur5e import solve_ik
    tip = np.eye(4)
    tip[2, 3] = 0.15
    for _ in range(50):
        q0 = rng.uniform(-2.5, 2.5, 6)
        q_goal = q0 + rng.uniform(-0.2, 0.2, 6)
        target = forward_kinematics(q_goal) @ tip
        q, ok = solve_ik(target, q0, tip)
        assert ok
        reached = forward_kinematics(q) @ tip
        assert np.allclose(reached[:3, 3], target[:3, 3], atol=1e-5)
        assert np.allclose(reached[:3, :3], target[:3, :3], atol=1e-5)


def test_contact_points_just_off_the_outline_are_snapped_onto_it(rng):
    from lifespan_sim.contacts import snap_to_outline
    from shapely.geometry import Point
    solid = load_tool('tool1').solid
    pts = np.column_stack([rng.uniform(-0.07, 0.07, 400), rng.uniform(-0.03, 0.18, 400),
                           rng.uniform(-0.003, 0.003, 400)])
    out = snap_to_outline(pts, solid, max_m=0.005)
    assert np.array_equal(out[:, 2], pts[:, 2])
    for p, q in zip(pts, out):
        d = solid.distance(Point(p[0], p[1]))
        if d == 0.0 or d > 0.005:
            assert np.array_equal(p, q)                 # inside, or too far: unchanged
        else:
            assert solid.distance(Point(q[0], q[1])) < 1e-9
            assert np.linalg.norm(q[:2] - p[:2]) == pytest.approx(d, rel=1e-6, abs=1e-9)


def test_the_solvers_choices_along_the_plate_normal_are_kept_out_of_the_loads():
    """Object-Moving: no friction along the normal, points on the mid-plane; else 15%+ z."""
    from lifespan_sim.scripted import push_at_offset
    u = 0.0                                             # the middle of Tool1's front face
    shares, planar, heights = [], [], []
    for keep in (False, True):
        env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1', out_of_plane_as_solved=keep))
        try:
            history = push_at_offset(env, u, seed=0)['history']
        finally:
            env.close()
        shares.append(history.planar_fraction_dropped())
        planar.append(history.force[:, :2])
        heights.append(np.abs(history.point[:, 2]).max())
    assert ObjectMovingConfig().out_of_plane_as_solved is False
    assert shares[0] < 0.01 < 0.15 < shares[1]
    # The same physics either way: only the recorded z component differs.
    assert np.array_equal(planar[0], planar[1])
    assert heights[0] == 0.0 < heights[1]
    with pytest.raises(ValueError, match='out_of_plane_as_solved'):
        ObjectMovingConfig(out_of_plane_as_solved='no')


def _lower_onto_floor(guard: bool):
    """Push the tool down through the floor from the start pose; per-substep floor contacts."""
    e = type('Env', (ObjectMovingEnv,), {'floor_guard': guard})(
        ObjectMovingConfig(randomization=FIXED))
    try:
        e.reset(seed=0)
        counts, filtered = [], []
        c, robot = e.client, e.robot

        def hook(k):
            counts.append(len(c.getContactPoints(robot.body, e.floor, robot.tool_links[0], -1)))
            filtered.append(e._floor_filtered)
        e.substep_hook = hook
        xy = e.ee_xy()
        way = [e._command.copy()]
        for z in np.linspace(e.plate_z, -0.02, 6)[1:]:
            way.append(robot.ik([xy[0], xy[1], z], rest=list(way[-1])))
        e.move(way, 240)
        return np.array(counts), np.array(filtered), e.robot.tool_lowest_z()
    finally:
        e.close()


def test_the_floor_guard_lets_every_tool_floor_contact_through():
    # The tool-floor pair is filtered out while the tool is far above the floor (the
    # env's speed-up); driven down into the floor, the guard must enable the pair before
    # the first contact, so the contacts are those of the pair always on.
    ref, ref_filtered, _ = _lower_onto_floor(False)
    got, filtered, lowest = _lower_onto_floor(True)
    assert not ref_filtered.any() and filtered[0] and not filtered[-1]
    assert ref.max() > 0 and lowest < 0.01                   # the tool reached the floor
    first = int(np.argmax(ref > 0))
    assert filtered[:first].sum() < first                    # enabled before the first contact
    assert int(np.argmax(got > 0)) == first
    assert np.array_equal(got[:first + 1], ref[:first + 1])


def test_the_robot_s_own_floor_contact_carries_no_force():
    # Filtered out by the floor guard: with the guard off it is there, and inert.
    from lifespan_sim.base import ROBOT_ON_FLOOR_LINKS
    e = type('Env', (ObjectMovingEnv,), {'floor_guard': False})(
        ObjectMovingConfig(randomization=FIXED))
    forces = []
    try:
        e.reset(seed=0)
        robot = e.robot

        def hook(k):
            for link in ROBOT_ON_FLOOR_LINKS:
                forces.extend(p[9] for p in e.client.getContactPoints(
                    robot.body, e.floor, link, -1))
        e.substep_hook = hook
        rng = np.random.default_rng(0)
        for _ in range(30):
            _, _, term, trunc, _ = e.step(rng.uniform(-1, 1, 2))
            if term or trunc:
                e.reset()
    finally:
        e.close()
    assert len(forces) >= 30 * 60 and max(forces) == 0.0
    guarded = ObjectMovingEnv(ObjectMovingConfig(randomization=FIXED))
    try:
        guarded.reset(seed=0)
        guarded.step(np.zeros(2))
        assert not guarded.client.getContactPoints(guarded.robot.body, guarded.floor)
    finally:
        guarded.close()


def test_a_seed_gives_its_episode_whatever_ran_before_in_the_same_env():
    # The floor guard's filter calls re-sort Bullet's pairs: made at every reset, the same
    # push (Tool4, +0.7 of its front face, nothing randomized) gave two different
    # episodes in turn. Not covered (the README says so): after an episode that brought
    # the tool within FLOOR_GUARD_M of the floor, which no task does, the env's later
    # episodes are no longer a fresh env's.
    from lifespan_sim.scripted import push_at_offset
    start = (0.45, 0.0)
    e = ObjectMovingEnv(ObjectMovingConfig(tool='tool4', randomization=FIXED,
                                           object_start_low_m=start,
                                           object_start_high_m=start))
    try:
        runs = [push_at_offset(e, -0.00755, seed)['history'] for seed in (0, 1, 2, 0)]
    finally:
        e.close()
    for other in runs[1:]:
        assert np.array_equal(runs[0].time, other.time)
        assert np.array_equal(runs[0].force, other.force)


@pytest.mark.parametrize('smooth', [False, True])
@pytest.mark.parametrize('n_way,substeps', [(1, 60), (4, 60), (4, 3), (3, 7)])
def test_joint_targets_follow_the_way_points_substep_by_substep(n_way, substeps, smooth):
    """The vectorised targets equal the per-substep formula, to the bit, and end at the end."""
    from lifespan_sim.base import joint_targets
    way = [np.random.default_rng(n_way).normal(size=6) for _ in range(n_way + 1)]
    got = joint_targets(way, substeps, smooth)
    assert len(got) == substeps
    for k, target in enumerate(got):
        f = (k + 1) / substeps
        if smooth:
            f = 3.0 * f * f - 2.0 * f * f * f
        pos = f * n_way
        i = min(int(pos), n_way - 1)
        assert np.array_equal(target, way[i] + (pos - i) * (way[i + 1] - way[i]))
    np.testing.assert_allclose(got[-1], way[-1], rtol=0, atol=1e-12)
