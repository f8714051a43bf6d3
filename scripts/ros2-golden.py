"""Writes the ROS 2 CDR test vectors of robot-bridge/tests/bridge/ros2_wire.rs with an independent
serializer (rosbags, which zenoh-ros2-sdk uses), from the shipped .msg files, and prints the
type hashes zenoh-ros2-sdk computes from the same files.

    python scripts/ros2-golden.py robot-bridge/ros2/msg robot-bridge/tests/data/ros2

Needs `pip install zenoh-ros2-sdk==0.1.8` (rosbags comes with it)."""

import json
import pathlib
import sys

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

msg_dir = pathlib.Path(sys.argv[1])
out_dir = pathlib.Path(sys.argv[2]) if len(sys.argv) > 2 else None

store = get_typestore(Stores.EMPTY)
types = {}
for path in sorted(msg_dir.glob("*/msg/*.msg")):
    name = f"{path.parent.parent.name}/msg/{path.stem}"
    types.update(get_types_from_msg(path.read_text(), name))
store.register(types)

Time = store.types["builtin_interfaces/msg/Time"]
Duration = store.types["builtin_interfaces/msg/Duration"]
Header = store.types["std_msgs/msg/Header"]
JointState = store.types["sensor_msgs/msg/JointState"]
JointTrajectory = store.types["trajectory_msgs/msg/JointTrajectory"]
JointTrajectoryPoint = store.types["trajectory_msgs/msg/JointTrajectoryPoint"]
Float64MultiArray = store.types["std_msgs/msg/Float64MultiArray"]
MultiArrayLayout = store.types["std_msgs/msg/MultiArrayLayout"]

f64 = lambda values: np.array(values, dtype=np.float64)
vectors = {
    # The same messages as robot-bridge/tests/bridge/ros2_wire.rs builds.
    "joint_state": JointState(
        header=Header(stamp=Time(sec=1700000000, nanosec=123456789), frame_id="base"),
        name=["head_pan", "left_s0", "left_s1"],
        position=f64([0.25, -0.5, 1.0]),
        velocity=f64([]),
        effort=f64([0.0, 1.5, -2.5]),
    ),
    "joint_trajectory": JointTrajectory(
        header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""),
        joint_names=["left_s0", "left_s1"],
        points=[
            JointTrajectoryPoint(
                positions=f64([0.1 * k, -0.2 * k]),
                velocities=f64([0.5, -1.0]) if k else f64([0.0, 0.0]),
                accelerations=f64([]),
                effort=f64([]),
                time_from_start=Duration(sec=0, nanosec=10_000_000 * (k + 1)),
            )
            for k in range(3)
        ],
    ),
    "float64_multi_array": Float64MultiArray(
        layout=MultiArrayLayout(dim=[], data_offset=0), data=f64([0.5, -0.25, 3.0])
    ),
}
for name, message in vectors.items():
    data = bytes(store.serialize_cdr(message, message.__msgtype__))
    if out_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"{name}.cdr.hex").write_text(data.hex() + "\n")
    print(name, len(data), "bytes")

try:
    from zenoh_ros2_sdk.message_registry import get_registry
    from zenoh_ros2_sdk.utils import get_type_hash, load_dependencies_recursive

    registry = get_registry(str(msg_dir))
    hashes = {}
    for path in sorted(msg_dir.glob("*/msg/*.msg")):
        name = f"{path.parent.parent.name}/msg/{path.stem}"
        text = path.read_text()
        deps = load_dependencies_recursive(name, text, registry)
        hashes[name] = get_type_hash(name, msg_definition=text, dependencies=deps)
    text = json.dumps(hashes, indent=1, sort_keys=True)
    if out_dir:
        (out_dir / "type_hashes.json").write_text(text + "\n")
    print(text)
except ImportError as e:
    print("zenoh-ros2-sdk is not installed, no hashes:", e)
