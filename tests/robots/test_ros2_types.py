"""The other message types of --robot ros2, against ros2-sim: TwistStamped commands, CompressedImage frames."""

import pytest

pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")

from ros2_sim_proc import FAST, FAST_SIM, OdomWatcher, SimProcess  # noqa: E402

from navguard.robots.ros2 import Ros2Robot, Ros2Settings  # noqa: E402
from navguard.types import Move, Stop, Turn  # noqa: E402


@pytest.mark.parametrize("image_format", ["png", "jpeg"])
def test_twist_stamped_and_compressed_images(image_format):
    sim = SimProcess(*FAST_SIM, "--cmd-vel-type", "geometry_msgs/TwistStamped", "--set", f"image_format={image_format}")
    robot = None
    try:
        robot = Ros2Robot(Ros2Settings(domain_id=sim.domain, cmd_vel_type="geometry_msgs/TwistStamped",
                                       image_topic="/camera/image_raw/compressed",
                                       image_type="sensor_msgs/CompressedImage", **FAST))
        obs = robot.observe()
        assert obs.camera is not None and obs.camera.shape == (240, 320, 3)
        assert robot.execute(Turn(angle_deg=15)).turned_rad == pytest.approx(0.2618, abs=0.06)
        ex = robot.execute(Move(distance_mm=250))
        assert ex.moved_m == pytest.approx(0.25, abs=0.015) and not ex.collided, ex.stopped_reason
    finally:
        if robot is not None:
            robot.close()
        sim.stop()


def test_stop_holds_the_base_still():
    """After a Stop the base stays at rest (the latch sends zero), until the next Move or Turn."""
    sim = SimProcess(*FAST_SIM)
    watcher = OdomWatcher(sim.domain)
    robot = Ros2Robot(Ros2Settings(domain_id=sim.domain, **FAST))
    try:
        robot.execute(Turn(angle_deg=15))
        robot.execute(Stop())
        robot.send_velocity(0.3, 0.0)  # a velocity after the Stop is gated to zero by the latch
        still = watcher.wait_for(lambda s: True, timeout_s=5)
        moving = watcher.wait_for(lambda s: abs(s[3]) > 0.0, timeout_s=1.0)
        assert still is not None and moving is None
        assert robot.execute(Move(distance_mm=150)).moved_m == pytest.approx(0.15, abs=0.015)  # re-armed
    finally:
        robot.close()
        watcher.close()
        sim.stop()


def test_the_map_is_latched_for_a_late_subscriber():
    """/map is published once (and after each reset) with transient-local QoS: rviz2 or a node that
    joins later still gets the room, as from a map server."""
    import time

    from nav_msgs.msg import OccupancyGrid

    from navguard.robots.ros2 import NodeThread, qos_profile
    from navguard.world.occupancy import occupancy_grid
    from navguard.world.presets import make_scenario

    sim = SimProcess(world="mixed", seed=3)
    ros = NodeThread("late_map", domain_id=sim.domain)
    got = []
    try:
        time.sleep(1.0)  # the map went out before this node existed
        ros.node.create_subscription(OccupancyGrid, "/map", got.append, qos_profile("latched"))
        ros.start()
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        ros.close()
        sim.stop()
    assert len(got) == 1
    want = occupancy_grid(make_scenario("mixed", 3).describe())
    assert (got[0].info.height, got[0].info.width) == want.cells.shape
    assert list(got[0].data) == want.cells.ravel().tolist()
