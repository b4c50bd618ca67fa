"""
What each task needs on the robot: its calibration, its service, its dry-run scene.

The hardware side of the task registry: a task's :class:`~lifespan_sim.tasks.TaskSpec`
names its class here (``hardware``), and ``hardware_node`` looks the task up through it
instead of branching on its name. A task that runs on the robot adds one class with these
three methods and names it in its spec.
"""

import math


class TableTask:
    """Object-Moving: the table calibration, :class:`HardwareService`, the synthetic table."""

    calibration_name = 'the table calibration (lifespan-calibrate)'

    @staticmethod
    def load_calibration(path):
        from lifespan_sim.hardware.perception import TablePlane
        return TablePlane.load(path)

    @staticmethod
    def make_service(arm, camera, calibration, tool: str):
        from lifespan_sim.hardware.service import HardwareObjectMovingConfig, HardwareService
        from lifespan_sim.object_moving import ObjectMovingConfig
        return HardwareService(arm, camera, calibration, HardwareObjectMovingConfig(
            task=ObjectMovingConfig(tool=tool)))

    @staticmethod
    def dry_run(tool: str):
        """Return ``(fake arm, synthetic scene, calibration)``."""
        from lifespan_sim.hardware.fake_rtde import FakeUr
        from lifespan_sim.hardware.perception import TablePlane
        from lifespan_sim.hardware.synthetic import SyntheticTable
        fake = FakeUr(pose=(0.30, 0.10, 0.20, math.pi, 0.0, 0.0))
        scene = SyntheticTable()
        return fake, scene, TablePlane.calibrate(scene.render(), scene.board)


class DoorTask:
    """Door-Opening: the door's marker calibration, :class:`HardwareDoorService`."""

    calibration_name = 'the door calibration (lifespan-calibrate --door)'

    @staticmethod
    def load_calibration(path):
        from lifespan_sim.hardware.door import DoorCalibration
        return DoorCalibration.load(path)

    @staticmethod
    def make_service(arm, camera, calibration, tool: str):
        from lifespan_sim.door_opening import DoorOpeningConfig
        from lifespan_sim.hardware.door import HardwareDoorConfig, HardwareDoorService
        return HardwareDoorService(arm, camera, calibration, HardwareDoorConfig(
            task=DoorOpeningConfig(tool=tool)))

    @staticmethod
    def dry_run(tool: str):
        """Return ``(fake arm, synthetic scene, calibration)``."""
        from lifespan_sim.hardware.door import dry_run_door
        return dry_run_door(tool)
