"""A lock-step hand-and-table driver in real rclpy, as docs/rig-ros2.toml describes one.

It answers every hand command (std_msgs/msg/Float64MultiArray on /hand_controller/commands,
in the rig file's command_joints order) with a table state and a hand state
(sensor_msgs/msg/JointState), stamped 20 ms apart from zero, like a forward-position-controller
rig at 50 Hz. Each finger closes toward its command and stops where it meets the object; its
effort rises past the rig file's threshold there. Where a finger meets the object depends on the
table's yaw, the object and the session, so different objects give different contacts. Nothing
here is random: the same commands always get the same states. feel sends the table's command
before each hand command, on another topic; a middleware may deliver the two in either order
(DDS does), so each step waits for the table command that goes with its hand command (up to
TABLE_WAIT_S, then steps with the latest) and the states do not depend on delivery order.

Usage: driver.py OBJECT SESSION LOG_JSON [SECONDS]
  OBJECT: disc (a finger meets it at the same angle at every yaw) or lobed (three lobes).
  Writes LOG_JSON at the end: the hand stamps it published, in order, and the time from
  each state to the command that answered it (feel's turnaround), in seconds.
"""

import json
import math
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

HAND = ["bh_j11_joint", "bh_j21_joint", "bh_j12_joint", "bh_j22_joint", "bh_j32_joint",
        "bh_j13_joint", "bh_j23_joint", "bh_j33_joint"]
TABLE = ["table_x", "table_y", "table_z", "table_yaw"]
STIFFNESS = 20000.0      # effort per radian past the surface
PERIOD_NS = 20_000_000   # 50 Hz
TABLE_WAIT_S = 0.5       # how long a hand command waits for its table command


def surface(obj, session, finger, yaw):
    """The finger angle at which finger `finger` meets the object at table yaw `yaw`."""
    phase = finger * 2 * math.pi / 3 + 0.01 * session
    if obj == "disc":
        return 0.9 + 0.002 * math.sin(yaw + phase)
    if obj == "lobed":
        return 0.8 + 0.12 * math.sin(3 * yaw + phase)
    raise SystemExit(f"driver: unknown object {obj!r} (disc or lobed)")


def main():
    obj, session, log_path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    limit = float(sys.argv[4]) if len(sys.argv) > 4 else 600.0
    surface(obj, session, 0, 0.0)
    rclpy.init()
    node = rclpy.create_node("feel_test_driver")
    hand_pub = node.create_publisher(JointState, "/hand/joint_states", 10)
    table_pub = node.create_publisher(JointState, "/table/joint_states", 10)
    st = {"fingers": [0.0, 0.0, 0.0], "spread": [0.0, 0.0], "table": [0.0, 0.0, 0.18, 0.0],
          "table_cmd": [0.0, 0.0, 0.18, 0.0], "n": 0, "commands": 0, "table_commands": 0}
    stamps, turnaround = [], []
    last_state = [None]

    def approach(current, target, step):
        d = target - current
        return target if abs(d) <= step else current + math.copysign(step, d)

    def publish():
        st["n"] += 1
        sec, nsec = divmod(st["n"] * PERIOD_NS, 1_000_000_000)
        t = JointState()
        t.header.stamp.sec, t.header.stamp.nanosec = sec, nsec
        t.name, t.position = TABLE, list(st["table"])
        table_pub.publish(t)
        h = JointState()
        h.header.stamp.sec, h.header.stamp.nanosec = sec, nsec + 1
        h.name = HAND
        yaw = st["table"][3]
        f = st["fingers"]
        # A tiny deterministic ripple, so holds are not all one value.
        ripple = [((st["n"] * 2654435761 + i * 40503) % 1000 / 1000 - 0.5) * 2e-4 for i in range(3)]
        h.position = st["spread"] + [f[i] + ripple[i] for i in range(3)] + [x / 3 for x in f]
        h.effort = [0.0, 0.0] + [max(0.0, f[i] - surface(obj, session, i, yaw)) * STIFFNESS
                                 for i in range(3)] + [0.0, 0.0, 0.0]
        hand_pub.publish(h)
        stamps.append(st["n"] * PERIOD_NS + 1)
        last_state[0] = time.perf_counter()

    tables, hands = [], []  # commands received, not yet stepped on

    def on_table(m):
        tables.append(list(m.data))
        st["table_commands"] += 1

    def on_hand(m):
        if last_state[0] is not None:
            turnaround.append(time.perf_counter() - last_state[0])
            last_state[0] = None
        hands.append((list(m.data), time.monotonic()))

    def step():
        """Steps on the oldest hand command once its table command is in (or waited for)."""
        while hands:
            d, arrived = hands[0]
            if not tables and time.monotonic() - arrived < TABLE_WAIT_S:
                return
            hands.pop(0)
            if tables:
                st["table_cmd"] = tables.pop(0)
            on_step(d)

    def on_step(d):
        st["commands"] += 1
        tc = st["table_cmd"]
        st["table"][0], st["table"][1] = tc[0], tc[1]
        st["table"][2] = approach(st["table"][2], tc[2], 0.002)
        st["table"][3] = approach(st["table"][3], tc[3], 0.05)
        # d: bh_j12, bh_j22, bh_j32, bh_j11, bh_j21
        yaw = st["table"][3]
        for i in range(3):
            # Lowered onto the object, a finger stops a little past its surface.
            stop = surface(obj, session, i, yaw) + 0.05 if st["table"][2] < 0.16 else 2.5
            st["fingers"][i] = approach(st["fingers"][i], min(d[i], stop), 0.1)
        st["spread"] = [d[3], d[4]]
        publish()

    node.create_subscription(Float64MultiArray, "/table_controller/commands", on_table, 10)
    node.create_subscription(Float64MultiArray, "/hand_controller/commands", on_hand, 10)
    start = time.time()
    last_commands, idle = -1, time.time()
    while time.time() - start < limit:
        rclpy.spin_once(node, timeout_sec=0.005 if hands else 0.05)
        step()
        if st["commands"] != last_commands:
            last_commands, idle = st["commands"], time.time()
        elif st["commands"] > 0 and time.time() - idle > 3:
            break
    with open(log_path, "w") as out:
        json.dump({"hand_commands": st["commands"], "table_commands": st["table_commands"],
                   "stamps": stamps, "turnaround_s": turnaround}, out)
    print(f"driver ({obj} {session}): {st['commands']} hand commands, {st['table_commands']} table "
          f"commands, {st['n']} states", flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
