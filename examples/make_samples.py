"""Writes the small sample inputs of README's import examples from a shipped
reference recording, via `feel convert --to csv` of recordings/box1/session-03.mcap:

- data/box1/session-03/location-NN.csv: the 30 contacts' 50 x 5 matrices
  (finger 1, finger 2, finger 3, spread, wrist yaw; radians), the layout
  `feel import matrices` reads;
- dumps/hand/ and dumps/contact/: yarpdatadumper logs of the first five
  contacts (joint values in degrees, 16 values per line, the fingers at 7-9,
  the spread at 10 and the wrist yaw at 15), the layout `feel import yarp`
  reads.

Usage: python3 examples/make_samples.py TABLES_FOLDER (samples.csv, contacts.csv).
"""
import csv
import math
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
tables = sys.argv[1]

# Matrices, one file per contact.
by_contact = {}
with open(os.path.join(tables, "contacts.csv")) as f:
    for row in csv.DictReader(f):
        by_contact.setdefault(int(row["contact"]), []).append(row)
out = os.path.join(here, "data", "box1", "session-03")
os.makedirs(out, exist_ok=True)
windows = []
for contact, rows in sorted(by_contact.items()):
    rows.sort(key=lambda r: int(r["sample"]))
    location = int(rows[0]["location"])
    windows.append((location, int(rows[0]["start_nanos"]), int(rows[0]["end_nanos"])))
    with open(os.path.join(out, f"location-{location:02d}.csv"), "w") as f:
        for r in rows:
            f.write(",".join(f"{float(r[c]):.9f}" for c in ["f1", "f2", "f3", "spread", "yaw"]) + "\n")

# YARP dumps of the first five contacts: every joint state from the first
# contact's approach to the fifth's release.
columns = {"bh_j12_joint": 7, "bh_j22_joint": 8, "bh_j32_joint": 9, "bh_j11_joint": 10, "table_yaw": 15}
states = {}
with open(os.path.join(tables, "samples.csv")) as f:
    for row in csv.DictReader(f):
        if row["joint"] in columns:
            states.setdefault(int(row["stamp_nanos"]), {})[columns[row["joint"]]] = float(row["position"])
first, last = windows[0][1] - 500_000_000, windows[4][2] + 500_000_000
base = 1_765_000_000.0  # the dump's clock: seconds since the epoch
hand = os.path.join(here, "dumps", "hand")
contact = os.path.join(here, "dumps", "contact")
for d, port in [(hand, "/bh8/state:o"), (contact, "/explore/contact:o")]:
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "info.log"), "w") as f:
        f.write(f"Type: Bottle;\n[{base:.1f}] {port} [connected]\n")
with open(os.path.join(hand, "data.log"), "w") as f:
    n = 0
    for stamp in sorted(states):
        values = states[stamp]
        if not (first <= stamp <= last) or len(values) != len(columns):
            continue
        line = [0.0] * 16
        for column, rad in values.items():
            line[column] = math.degrees(rad)
        f.write(f"{n} {base + stamp / 1e9:.6f} " + " ".join(f"{v:.4f}" for v in line) + "\n")
        n += 1
with open(os.path.join(contact, "data.log"), "w") as f:
    n = 0
    for location, start, end in windows[:5]:
        f.write(f"{n} {base + start / 1e9:.6f} {location} start\n")
        f.write(f"{n + 1} {base + end / 1e9:.6f} {location} end\n")
        n += 2
