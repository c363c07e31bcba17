#!/usr/bin/env python3
"""Writes the simulator scenes of the pre-training set (data/scenes/pretrain/short-scenes.json).

Each row overrides the stretch, seed, sensor and densities of its route's scene
(data/scenes/pretrain/<route>.json); the route file is referenced by absolute path so the scenes
can live in any output folder. Prints one scene name per line.
    scripts/pretrain-scenes.py OUTPUT_DIR
"""
import json
import os
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pretrain = os.path.join(root, "data", "scenes", "pretrain")
out = sys.argv[1]
os.makedirs(out, exist_ok=True)
table = json.load(open(os.path.join(pretrain, "short-scenes.json")))
for row in table["scenes"]:
    scene = json.load(open(os.path.join(pretrain, row["route"] + ".json")))
    scene["name"] = "pretrain-" + row["name"] + "-sim"
    scene["seed"] = row["seed"]
    scene["stretch"] = {"start_m": row["start_m"], "length_m": row["length_m"]}
    scene["drives"][0]["route"]["file"] = os.path.join(pretrain, row["route"] + ".csv")
    scene["sensor"]["model"] = row["sensor"]
    scene["sensor"]["rate_hz"] = row["rate_hz"]
    for key in ("buildings_per_100m", "trees_per_100m", "parked_car_occupancy"):
        scene["density"][key] = row[key]
    path = os.path.join(out, row["name"] + ".json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(scene, f, indent=1)
    os.replace(tmp, path)
    print(row["name"])
