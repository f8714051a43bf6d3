"""A fake ROS 2 arm for the bridge's tests, built on zenoh-ros2-sdk (a third-party ROS 2 over
Zenoh client, in pure Python): it publishes `sensor_msgs/msg/JointState` at 100 Hz,
subscribes to the `joint_trajectory_controller`'s `trajectory_msgs/msg/JointTrajectory`
topic, and "executes" each trajectory it receives by replaying its positions at their
`time_from_start`, as the controller would. A newer trajectory replaces the running one on
receipt, as `joint_trajectory_controller` does: the arm goes from where it is to the new
first point by its time (linearly here, by a spline there), then follows the new points. Every trajectory received is written, as JSON
lines, to --out. Message definitions come from --msgs (the shipped .msg files), so the SDK
computes its own type hashes from them and clones nothing.

    python tests/ros2/fake_arm.py --router 127.0.0.1:7447 --msgs robot-bridge/ros2/msg \
        --joints left_s0,left_s1,... --positions 0,0,... --out received.jsonl

Faults, for the failure tests: --missing JOINT leaves a joint out of the states,
--stale-after S stops the states S seconds after a trajectory arrives, --no-controller
subscribes to nothing (a controller that is not running)."""

import argparse
import collections
import json
import os
import sys
import threading
import time

parser = argparse.ArgumentParser()
parser.add_argument("--router", default="127.0.0.1:7447")
parser.add_argument("--msgs", required=True)
parser.add_argument("--joints", required=True)
parser.add_argument("--positions", required=True)
parser.add_argument("--out", required=True)
parser.add_argument("--ready", help="a file written once everything is declared")
parser.add_argument("--domain", type=int, default=0)
parser.add_argument("--states-topic", default="/joint_states")
parser.add_argument("--trajectory-topic", default="/joint_trajectory_controller/joint_trajectory")
parser.add_argument("--missing")
parser.add_argument("--stale-after", type=float)
parser.add_argument("--no-controller", action="store_true")
parser.add_argument("--seconds", type=float, default=600.0, help="exit after this long")
args = parser.parse_args()

# Explicit loopback endpoints only: a client of the test's router, no scouting.
os.environ["ZENOH_CONFIG_OVERRIDE"] = (
    'mode="client";scouting/multicast/enabled=false;scouting/gossip/enabled=false'
)

import numpy as np  # noqa: E402
from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber, get_message_class  # noqa: E402
from zenoh_ros2_sdk.message_registry import get_registry  # noqa: E402

get_registry(args.msgs)
host, port = args.router.rsplit(":", 1)
joints = args.joints.split(",")
posture = [float(v) for v in args.positions.split(",")]
assert len(posture) == len(joints), "one position per joint"
lock = threading.Lock()
stale_at = None

states = ROS2Publisher(
    topic=args.states_topic,
    msg_type="sensor_msgs/msg/JointState",
    node_name="fake_arm",
    domain_id=args.domain,
    router_ip=host,
    router_port=int(port),
)
# The publisher registered the message and what it refers to; now their classes exist.
Time = get_message_class("builtin_interfaces/msg/Time")
Header = get_message_class("std_msgs/msg/Header")
out = open(args.out, "a", buffering=1)


# What the controller follows: when (monotonic s) to be at which positions, and where the
# arm was when the trajectory arrived (what it moves from toward the first point).
schedule = collections.deque()
leaving = None


def advance():
    """Moves the posture along the schedule to now."""
    global posture, leaving
    now = time.monotonic()
    with lock:
        while schedule and schedule[0][0] <= now:
            posture = list(schedule.popleft()[1])
            leaving = None
        if schedule and leaving is not None:
            (t0, q0), (t1, q1) = leaving, schedule[0]
            u = min(max((now - t0) / (t1 - t0), 0.0), 1.0) if t1 > t0 else 1.0
            posture = [a + (b - a) * u for a, b in zip(q0, q1)]


def on_trajectory(msg):
    global stale_at, leaving
    points = [
        (p.time_from_start.sec + p.time_from_start.nanosec * 1e-9, [float(q) for q in p.positions])
        for p in msg.points
    ]
    record = {
        "received_at": time.time(),
        "stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
        "joint_names": list(msg.joint_names),
        "t": [t for t, _ in points],
        "positions": [q for _, q in points],
        "velocities": [[float(v) for v in p.velocities] for p in msg.points],
    }
    out.write(json.dumps(record) + "\n")
    if args.stale_after is not None and stale_at is None:
        stale_at = time.monotonic() + args.stale_after
    # A newer trajectory replaces the running one, as in the controller.
    now = time.monotonic()
    with lock:
        schedule.clear()
        schedule.extend((now + t, q) for t, q in points)
        leaving = (now, list(posture))


subscriber = None
if not args.no_controller:
    subscriber = ROS2Subscriber(
        topic=args.trajectory_topic,
        msg_type="trajectory_msgs/msg/JointTrajectory",
        callback=on_trajectory,
        node_name="joint_trajectory_controller",
        domain_id=args.domain,
        router_ip=host,
        router_port=int(port),
    )

if args.ready:
    with open(args.ready, "w") as f:
        f.write("ready\n")

deadline = time.monotonic() + args.seconds
while time.monotonic() < deadline:
    advance()
    if stale_at is None or time.monotonic() < stale_at:
        with lock:
            named = [(n, q) for n, q in zip(joints, posture) if n != args.missing]
        now = time.time()
        states.publish(
            header=Header(stamp=Time(sec=int(now), nanosec=int((now % 1) * 1e9)), frame_id=""),
            # Like a real robot: more joints than the arm, in an order of its own.
            name=["head_pan"] + [n for n, _ in reversed(named)],
            position=np.array([0.0] + [q for _, q in reversed(named)], dtype=np.float64),
            velocity=np.zeros(len(named) + 1),
            effort=np.array([], dtype=np.float64),
        )
    time.sleep(0.01)
states.close()
if subscriber:
    subscriber.close()
sys.exit(0)
