"""Listens to /tf on the ROS 2 graph as a plain Zenoh session (eclipse-zenoh), decoding each message
with rosbags' TFMessage: no feel code, no rclpy (the ROS 2 wheels have no tf2_msgs). Prints one
JSON object: the messages received and every child frame seen.

Usage: tf_listener.py SECONDS   (connects to the router on tcp/127.0.0.1:7447)
"""

import json
import sys
import threading
import time

import zenoh
from rosbags.typesys import Stores, get_typestore

typestore = get_typestore(Stores.ROS2_JAZZY)
TF = "tf2_msgs/msg/TFMessage"


def main():
    seconds = float(sys.argv[1])
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
    session = zenoh.open(conf)
    lock = threading.Lock()
    seen = {"messages": 0, "frames": set(), "parents": set(), "errors": []}

    def on_tf(sample):
        try:
            m = typestore.deserialize_cdr(bytes(sample.payload.to_bytes()), TF)
        except Exception as e:  # noqa: BLE001 - reported, not hidden
            with lock:
                seen["errors"].append(str(e))
            return
        with lock:
            seen["messages"] += 1
            for t in m.transforms:
                seen["frames"].add(t.child_frame_id)
                seen["parents"].add(t.header.frame_id)

    sub = session.declare_subscriber("0/tf/tf2_msgs::msg::dds_::TFMessage_/*", on_tf)
    time.sleep(seconds)
    sub.undeclare()
    session.close()
    print(json.dumps({"messages": seen["messages"], "frames": sorted(seen["frames"]),
                      "parents": sorted(seen["parents"]), "errors": seen["errors"][:3]}), flush=True)


if __name__ == "__main__":
    main()
