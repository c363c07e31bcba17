#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets under tests/fuzz/<target>/corpus/ (small valid files of
each format, and a few edge cases the readers accept). The h5_poses seeds need libhdf5:
h5_poses/make_seeds.cpp. Usage: python3 tests/fuzz/make_seeds.py"""
import json
import math
import os
import struct
import zlib

BASE = os.path.dirname(os.path.abspath(__file__))


def write(target, name, data):
    folder = os.path.join(BASE, target, "corpus")
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


POINTS = [(1.0, 2.0, 0.5, 0.3), (-3.0, 0.25, 1.5, 0.9), (10.0, -4.0, -1.0, 0.0)]


def scans():
    write("scan", "kitti_3pts.bin", b"".join(struct.pack("<4f", *p) for p in POINTS))
    write("scan", "oxford_planar_3pts.bin", b"".join(struct.pack("<3f", *[p[k] for p in POINTS]) for k in range(4)))
    write("scan", "nuscenes_2pts.bin", b"".join(struct.pack("<5f", *p, float(i)) for i, p in enumerate(POINTS[:2])))
    write("scan", "nclt_4pts.bin",
          b"".join(struct.pack("<3H2B", 20000 + i * 100, 20000 - i * 50, 20100, i * 10, i) for i in range(4)))
    write("scan", "kitti_nan_far.bin",
          struct.pack("<4f", math.nan, 0, 0, 0) + struct.pack("<4f", 5000, 0, 0, 0) + struct.pack("<4f", 1, 1, 1, 1))


def pcd():
    write("pcd", "ascii_xyzi.pcd", "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
          "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
          "DATA ascii\n1 2 3 0.5\n-1 0.25 4 1\n7 -8 0.5 0\n")
    header = ("VERSION 0.7\nFIELDS x y z intensity ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 2\n"
              "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n").encode()
    write("pcd", "binary_xyzi_ring.pcd", header + b"".join(struct.pack("<4fH", *p, 3) for p in POINTS[:2]))
    header = b"VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 2\nDATA binary\n"
    write("pcd", "binary_double_wh.pcd", header + b"".join(struct.pack("<3d", *p[:3]) for p in POINTS[:2]))
    write("pcd", "ascii_count2.pcd", "VERSION 0.7\nFIELDS x y z normal\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 2\n"
          "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 0 1\n4 5 6 1 0\n")
    header = b"VERSION 0.7\nFIELDS intensity x y z\nSIZE 1 2 2 4\nTYPE U I I I\nCOUNT 1 1 1 1\nPOINTS 2\nDATA binary\n"
    write("pcd", "binary_ints.pcd", header + struct.pack("<BhhiBhhi", 5, 1, -2, 3, 9, 100, -200, 300))


def ply():
    write("ply", "ascii_xyzi.ply", "ply\nformat ascii 1.0\ncomment fuzz seed\nelement vertex 3\nproperty float x\n"
          "property float y\nproperty float z\nproperty float intensity\nend_header\n1 2 3 0.5\n-1 0.25 4 1\n7 -8 0.5 0\n")
    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
              b"property float z\nproperty uchar intensity\nelement face 1\nproperty list uchar int vertex_indices\n"
              b"end_header\n")
    write("ply", "binary_le_face.ply",
          header + b"".join(struct.pack("<3fB", *p[:3], 7) for p in POINTS[:2]) + struct.pack("<B3i", 3, 0, 1, 0))
    header = (b"ply\nformat binary_big_endian 1.0\nelement camera 1\nproperty list uchar float params\n"
              b"property double focal\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
              b"property short intensity\nend_header\n")
    write("ply", "binary_be_camera.ply", header + struct.pack(">B2fd", 2, 1.0, 2.0, 3.0) +
          b"".join(struct.pack(">3dh", *p[:3], -3) for p in POINTS[:2]))
    write("ply", "ascii_skip_element.ply", "ply\nformat ascii 1.0\nelement info 2\nproperty int a\nelement vertex 2\n"
          "property double z\nproperty double y\nproperty double x\nobj_info x\nend_header\n1\n2\n1 2 3\n4 5 6\n")


def poses():
    rows = []
    for i in range(3):
        c, s = math.cos(0.1 * i), math.sin(0.1 * i)
        rows.append(f"{c} {-s} 0 {1.5 * i} {s} {c} 0 0.25 0 0 1 -0.5")
    write("pose", "kitti_poses.txt", "\n".join(rows) + "\n")
    write("pose", "tum.txt", "# timestamp tx ty tz qx qy qz qw\n0.0 1 2 3 0 0 0 1\n0.1,1.5,2,3,0,0,0.0499792,0.9987503\n"
          "0.2 2 2 3 0 0 0.0998334 0.9950042\n")
    write("pose", "times.txt", "0.000000e+00\n1.036224e-01\n2.072448e-01\n")
    write("pose", "calib.txt", "P0: 718.856 0 607.1928 0 0 718.856 185.2157 0 0 0 1 0\n"
          "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
          "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 "
          "9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01\n")
    write("pose", "oxford_ins.csv", "timestamp,ins_status,latitude,longitude,altitude,northing,easting,down,"
          "utm_zone,velocity_north,velocity_east,velocity_down,roll,pitch,yaw\n"
          "900000,INS_SOLUTION_GOOD,51.76,-1.26,110.0,5735000.0,620000.0,-110.0,30U,0,0,0,0.01,-0.02,1.5\n"
          "1100000,INS_SOLUTION_GOOD,51.76,-1.26,110.1,5735001.0,620000.5,-110.1,30U,0,0,0,0.01,-0.02,1.6\n")
    write("pose", "nclt_groundtruth.csv", "900000,1.0,2.0,-0.5,0.01,0.02,1.5\n1000000,nan,nan,nan,nan,nan,nan\n"
          "1100000,1.5,2.1,-0.5,0.01,0.02,1.6\n")


def manifests():
    seq = {"name": "00", "path": "sequences/00", "format": "kitti", "first_frame": 0, "last_frame": 10,
           "options": {"pose_frame": "camera"}}
    write("manifest", "kitti.json", json.dumps({"name": "kitti", "sensor": "HDL-64E", "voxel_size": 0.25,
                                                "train": [seq], "test": []}, indent=2))
    write("manifest", "mixed.json", json.dumps({
        "name": "mixed", "sensor": "os0", "voxel_size": 0.5,
        "train": [{"name": "a", "path": "/abs/oxford", "format": "oxford", "options": {"poses": "ins"}},
                  {"name": "b", "path": "../nclt/2012-01-08", "format": "nclt"}],
        "test": [{"name": "c", "path": "nusc", "format": "nuscenes", "options": {"scene": "scene-0061"}},
                 {"name": "d", "path": "g", "format": "generic", "first_frame": 3}]}))
    write("manifest", "qeoxford_test_only.json", json.dumps({"name": "q", "sensor": "HDL-32E", "voxel_size": 1e-3,
                                                             "train": [], "test": [{"name": "t", "path": ".",
                                                                                    "format": "qeoxford"}]}))


def tensor_file(metadata, tensors):
    """The LightLoc-VK tensor file (ops/tensor/tensor_file.cpp); tensors: (name, shape, floats)."""
    meta = json.dumps(metadata).encode()
    out = b"LLVKTNSR" + struct.pack("<IQ", 1, len(meta)) + meta + struct.pack("<I", len(tensors))
    for name, shape, values in tensors:
        out += struct.pack("<I", len(name)) + name.encode() + struct.pack("<II", 0, len(shape))
        out += b"".join(struct.pack("<Q", d) for d in shape)
        out += struct.pack("<Q", 4 * len(values)) + b"".join(struct.pack("<f", v) for v in values)
    return out + struct.pack("<I", zlib.crc32(out))


def models():
    # Width-1 encoder: its 11 layers need 27 * 8 + 1 * 3 + 27 * 2 = 246 weights (checkEncoderSizes).
    encoder = {"conv_planes": [1] * 9, "in_channels": 1}
    voxels = {"voxel_size": 0.25, "flip_z": True, "input": "xyz"}
    enc = [("encoder.conv1.kernel", [250], [0.01] * 250), ("encoder.conv1.bias", [1], [0.0])]
    classes = 2
    config = {"encoder": encoder, "voxels": voxels, "pooling": "average", "class_guidance": True,
              "coordinate_scale": 1.0, "regressor_kind": "mlp",
              "classifier": {"in_features": 1, "hidden1": 1, "hidden2": 1, "classes": classes, "dropout": 0.5},
              "regressor": {"channels": 1 + classes, "hidden": 6, "head_blocks": 0}}
    heads = [("cls_heads.fc1.weight", [4], [0.1] * 4), ("reg_heads.fc1.weight", [2, 50], [0.2] * 100)]
    base = {"kind": "lightloc-model", "version": 1, "mean": [1.0, 2.0, 3.0], "centres": [[0, 0, 0], [1, 1, 1]]}
    write("tensor_file", "model_mlp.llt", tensor_file(dict(base, config=config), enc + heads))
    memory = dict(config, regressor_kind="memory")
    mem = [("memory.descriptors", [3, 1], [0.5, -0.5, 1.0]), ("memory.coordinates", [3, 3], [0.0] * 9)]
    write("tensor_file", "model_memory.llt",
          tensor_file(dict(base, config=memory, memory={"rows": 3, "class_offsets": [0, 2, 3], "dims": 1}),
                      enc + heads + mem))
    hier = dict(config, hierarchy={"in_features": 1, "level1_classes": classes, "classes": 2, "hyper_hidden": 2,
                                   "hidden": 2})
    write("tensor_file", "model_hierarchical.llt",
          tensor_file(dict(base, config=hier, fine_centres=[[0, 0, 0]] * 4), enc + heads))
    write("tensor_file", "encoder.llt",
          tensor_file({"kind": "lightloc-encoder", "version": 1, "encoder": encoder, "voxels": voxels}, enc))
    write("tensor_file", "empty_checkpoint.llt", tensor_file({"kind": "checkpoint"}, []))


if __name__ == "__main__":
    scans()
    pcd()
    ply()
    poses()
    manifests()
    models()
