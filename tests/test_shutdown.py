"""
SIGTERM after a long serving run ends every server node promptly and cleanly.

Each installed server node runs as its own process (its own ROS domain), serves a long run
of calls from this process (sim_node: 1,200 Door-Opening steps, the run after which an
outside check once saw it ignore SIGTERM for ten minutes), and gets SIGTERM while idle and
again while busy: it must exit with code 0 within 10 s. The worker nodes' SIGTERM is in
``test_executables.py``; :mod:`lifespan_tools.shutdown` holds the spin loop and the exit
deadline that make this hold.
"""

import os
import signal
import subprocess
import threading
import time

from lifespan_fea.pushes import push_history
from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
from lifespan_tools.guard import call
from lifespan_tools.messages import history_to_msgs
from lifespan_tools.shutdown import EXIT_CODE
from lifespan_tools.tool import load_tool
from project_paths import INSTALL
import pytest

DOMAIN = 87


def start(package, name, tmp_path, *params):
    exe = INSTALL / package / 'lib' / package / name
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_LOG_DIR=str(tmp_path),
               HOME=str(tmp_path), LIFESPAN_CACHE_DIR=str(tmp_path / 'cache'))
    args = [str(exe)] + (['--ros-args'] + [x for p in params for x in ('-p', p)]
                         if params else [])
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


@pytest.fixture
def client():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node('shutdown_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def terminate(proc, timeout_s=10.0):
    """SIGTERM; return (exit code, seconds it took, output)."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        return None, time.monotonic() - t0, out
    return proc.returncode, time.monotonic() - t0, out


def serve_steps(node, calls: int, action, reset_seed=0):
    reset = node.create_client(ResetEpisode, 'reset')
    step = node.create_client(StepEpisode, 'step')
    assert reset.wait_for_service(timeout_sec=60.0) and step.wait_for_service(timeout_sec=60.0)
    done, served = True, 0
    while served < calls:
        if done:
            reply = call(reset, ResetEpisode.Request(seed=reset_seed + served), 60.0)
            assert reply.success, reply.message
        reply = call(step, StepEpisode.Request(action=action), 60.0)
        # A step the safety envelope stopped is served too: it ends the episode.
        assert reply.success or reply.envelope_stop, reply.message
        done = reply.terminated or reply.truncated
        served += 1
    return step


@pytest.mark.parametrize('task, calls, action', [('door_opening', 1200, [0.1, -0.3, -0.4]),
                                                 ('object_moving', 300, [0.5, 0.0])])
def test_sim_node_ends_on_sigterm_after_a_long_run(client, tmp_path, task, calls, action):
    proc = start('lifespan_sim', 'sim_node', tmp_path, 'task:=%s' % task)
    try:
        serve_steps(client, calls, action)
    finally:
        rc, took, out = terminate(proc)
    assert rc == 0 and took < 10.0, (rc, took, out[-2000:])
    assert 'Traceback' not in out


def test_sim_node_ends_on_sigterm_while_steps_are_coming(client, tmp_path):
    proc = start('lifespan_sim', 'sim_node', tmp_path, 'task:=door_opening')
    stop = threading.Event()
    try:
        step = serve_steps(client, 20, [0.1, -0.3, -0.4])

        def hammer():
            while not stop.is_set():
                try:
                    call(step, StepEpisode.Request(action=[0.1, -0.3, -0.4]), 2.0)
                except TimeoutError:
                    return
        threading.Thread(target=hammer, daemon=True).start()
        time.sleep(1.0)
    finally:
        rc, took, out = terminate(proc)
        stop.set()
    assert rc == 0 and took < 10.0, (rc, took, out[-2000:])


def test_fea_node_ends_on_sigterm_after_a_long_run(client, tmp_path):
    proc = start('lifespan_fea', 'fea_node', tmp_path, 'precompute_builtin:=false')
    try:
        rul = client.create_client(EstimateRul, 'estimate_rul')
        assert rul.wait_for_service(timeout_sec=60.0)
        tool = load_tool('tool1')
        history = history_to_msgs(push_history(tool, 'side', peak_force_n=20.0,
                                               n_samples=60))
        for _ in range(150):
            reply = call(rul, EstimateRul.Request(tool='tool1', history=history), 120.0)
            assert reply.success, reply.message
    finally:
        rc, took, out = terminate(proc)
    assert rc == 0 and took < 10.0, (rc, took, out[-2000:])


def test_hardware_node_ends_on_sigterm_after_a_long_run(client, tmp_path):
    proc = start('lifespan_sim', 'hardware_node', tmp_path, 'fake_robot:=true')
    try:
        serve_steps(client, 200, [0.3, 0.0])
    finally:
        rc, took, out = terminate(proc)
    assert rc == 0 and took < 10.0, (rc, took, out[-2000:])


def test_the_exit_deadline_forces_a_hung_process_out(tmp_path):
    """A process whose main thread hangs after shutdown is ended, the last resort first."""
    script = tmp_path / 'hang.py'
    script.write_text(
        'import threading, time\n'
        'from lifespan_tools.shutdown import exit_deadline\n'
        'down = threading.Event()\n'
        'exit_deadline(lambda: not down.is_set(), seconds=1.0, name="hung",\n'
        '              last_resort=lambda: print("arm stopped", flush=True))\n'
        'down.set()\n'
        'time.sleep(60)\n')
    t0 = time.monotonic()
    result = subprocess.run(['python', str(script)], capture_output=True, text=True,
                            timeout=30)
    assert result.returncode == EXIT_CODE and time.monotonic() - t0 < 10.0
    assert 'arm stopped' in result.stdout and 'forcing the exit' in result.stderr


@pytest.mark.parametrize('context_first', [False, True], ids=['close', 'shutdown_then_close'])
def test_learner_spin_thread_is_joined_before_exit(context_first):
    """
    The worker nodes' spin thread serves while up and is gone after ``close()``.

    A spin thread left inside rclpy's C++ code at interpreter exit aborts the process
    (exit -6, "terminate called without an active exception"): ``close()`` must join it,
    whether the context is still up (the trial runner) or already shut down by a signal.
    """
    import rclpy
    from lifespan_tools.base_node import spin_in_thread
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN + 1)
    node = rclpy.create_node('spin_owner', context=context)
    node.create_service(Trigger, 'ping', lambda req, res: setattr(res, 'success', True) or res)
    caller = rclpy.create_node('spin_caller', context=context)
    spinner = spin_in_thread(node)
    try:
        ping = caller.create_client(Trigger, 'ping')
        assert ping.wait_for_service(timeout_sec=10.0)
        future = ping.call_async(Trigger.Request())
        own = SingleThreadedExecutor(context=context)     # the caller's side only
        own.add_node(caller)
        own.spin_until_future_complete(future, timeout_sec=10.0)
        own.shutdown()
        assert future.done() and future.result().success
        if context_first:
            context.try_shutdown()
        spinner.close(timeout_s=5.0)
        assert not spinner._thread.is_alive()
    finally:
        spinner.close(timeout_s=1.0)
        caller.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
