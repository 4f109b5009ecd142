"""An rclpy node beside `feel rig serve`: reads the graph, the joint states and their publisher GIDs,
and moves the served table with commands of its own. Prints one JSON object.

Usage: probe.py SECONDS
"""

import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

FEEL = "feel_rig_serve"
TOPICS = ["/hand/joint_states", "/table/joint_states", "/hand_controller/commands", "/table_controller/commands",
          "/robot_description", "/tf_static", "/tf"]
TARGET_YAW = 0.3


def endpoint(info):
    q = info.qos_profile
    return {
        "node": info.node_name,
        "type": info.topic_type,
        "type_hash": str(info.topic_type_hash),
        "gid": list(info.endpoint_gid),
        "reliability": q.reliability.name,
        "durability": q.durability.name,
        "history": q.history.name,
        "depth": q.depth,
    }


def main():
    seconds = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("feel_probe")
    got = {"hand": [], "table": [], "robot_description": []}

    def on_hand(msg, info):
        got["hand"].append({"t": time.monotonic(), "names": list(msg.name), "positions": len(msg.position),
                            "gid": list(info["publisher_gid"]["data"]) if info.get("publisher_gid") else None})

    def on_table(msg, info):
        got["table"].append({"t": time.monotonic(), "names": list(msg.name), "position": list(msg.position),
                             "gid": list(info["publisher_gid"]["data"]) if info.get("publisher_gid") else None})

    node.create_subscription(JointState, "/hand/joint_states", on_hand, QoSProfile(depth=100))
    node.create_subscription(JointState, "/table/joint_states", on_table, QoSProfile(depth=100))
    table_cmd = node.create_publisher(Float64MultiArray, "/table_controller/commands", 10)
    hand_cmd = node.create_publisher(Float64MultiArray, "/hand_controller/commands", 10)
    # Until feel's node is in the graph.
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and FEEL not in node.get_node_names():
        rclpy.spin_once(node, timeout_sec=0.1)
    start = time.monotonic()
    late = None
    while time.monotonic() - start < seconds:
        rclpy.spin_once(node, timeout_sec=0.01)
        # A late joiner to the latched robot description, as RViz is.
        if late is None and time.monotonic() - start > seconds / 2:
            late = node.create_subscription(
                String, "/robot_description", lambda m: got["robot_description"].append(m.data),
                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # Lower the table a little and turn it: the served rig follows.
        if time.monotonic() - start > seconds / 3:
            table_cmd.publish(Float64MultiArray(data=[0.0, 0.0, 0.17, TARGET_YAW]))
            hand_cmd.publish(Float64MultiArray(data=[0.0, 0.0, 0.0, 1.0471975511965976, 1.0471975511965976]))
    graph = {
        "nodes": sorted(node.get_node_names()),
        "topics": {name: types for name, types in node.get_topic_names_and_types()},
        "publishers": {t: [endpoint(i) for i in node.get_publishers_info_by_topic(t)] for t in TOPICS},
        "subscribers": {t: [endpoint(i) for i in node.get_subscriptions_info_by_topic(t)] for t in TOPICS},
    }
    print(json.dumps({"received": got, "graph": graph, "start": start, "seconds": seconds}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
