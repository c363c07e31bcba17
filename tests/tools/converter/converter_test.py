#!/usr/bin/env python3
"""Checks of tools/convert_checkpoint.py on fabricated released-shape checkpoints (CPU only; the
heads' numerics against PyTorch are checked by converter_test.cpp):
  FullWidthInferenceTest  the released widths (15.78 M-parameter backbone, k = 25) are inferred
  RefusalsTest            bad input exits 2 naming the file and the key, and writes nothing
  CommandLineTest         the real command line's exit codes and --help
  InputsTest              merged state dicts, fp16, num_batches_tracked, mean/centres files, options

  /usr/bin/python3 tests/tools/converter/converter_test.py -v [TestClass]
"""
import contextlib
import io
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import released_checkpoints as rc  # noqa: E402
import convert_checkpoint  # noqa: E402
import tensor_file  # noqa: E402

SMALL_CLASSES = 5


class Completed:
    """What one converter run gave: exit status and its two output streams."""

    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def run_converter(*args):
    """Runs the converter's main() in this process (importing torch once per subprocess would
    dominate the test's time); CliTest checks the real command line."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = convert_checkpoint.main([str(a) for a in args])
        except SystemExit as e:  # argparse: --help and usage errors
            code = e.code
    return Completed(code, out.getvalue(), err.getvalue())


def run_command_line(*args):
    """Runs tools/convert_checkpoint.py as a user would."""
    return subprocess.run([sys.executable, rc.CONVERTER, *map(str, args)], capture_output=True, text=True)


def save_small(dir, seed, blocks=2, prefix=""):
    """Small released-shape checkpoints in `dir`; returns (paths dict, state dicts dict)."""
    g = torch.Generator().manual_seed(seed)
    planes = rc.SMALL_PLANES
    sds = {"backbone": rc.backbone_state_dict(planes, g),
           "cls": rc.classifier(planes[8], 11, 6, SMALL_CLASSES, g)[0],
           "reg": rc.regressor(SMALL_CLASSES + planes[8], 2 * (SMALL_CLASSES + planes[8]), blocks, g)[0]}
    paths = {}
    for name, sd in sds.items():
        paths[name] = os.path.join(dir, f"{prefix}{name}.pth")
        torch.save(sd, paths[name])
    return paths, sds


def split_args(paths):
    return ["--backbone", paths["backbone"], "--cls", paths["cls"], "--reg", paths["reg"]]


class FullWidthInferenceTest(unittest.TestCase):
    """The released widths, fabricated at full size (fp16 to keep the files small)."""

    def test_released_widths_and_parameter_counts(self):
        with tempfile.TemporaryDirectory() as dir:
            g = torch.Generator().manual_seed(7)
            backbone = rc.backbone_state_dict(rc.RELEASED_PLANES, g, dtype=torch.float16)
            self.assertEqual(len(backbone), 22)
            self.assertEqual(sum(t.numel() for t in backbone.values()), 15781632)
            cls, _ = rc.classifier(512, 512, 256, 25, g)
            reg, _ = rc.regressor(537, 1074, 2, g)
            paths = {}
            for name, sd in (("backbone", backbone), ("cls", cls), ("reg", reg)):
                paths[name] = os.path.join(dir, name + ".pth")
                torch.save(sd, paths[name])
            out = os.path.join(dir, "model.llt")
            result = run_converter(*split_args(paths), "--mean", 1, 2, 3, "--out", out)
            self.assertEqual(result.returncode, 0, result.stderr)
            meta, tensors = tensor_file.read(out)
            config = meta["config"]
            self.assertEqual(config["encoder"], {"conv_planes": rc.RELEASED_PLANES, "in_channels": 3})
            self.assertEqual(config["classifier"], {"in_features": 512, "hidden1": 512, "hidden2": 256,
                                                    "classes": 25, "dropout": 0.5})
            self.assertEqual(config["regressor"], {"channels": 537, "hidden": 1074, "head_blocks": 2})
            self.assertEqual(len(meta["centres"]), 25)
            count = lambda prefix, skip="running_": sum(  # noqa: E731
                t.size for k, t in tensors.items() if k.startswith(prefix) and skip not in k)
            # Reference 1.4: encoder 15,781,632; cls head 401,945; reg head 5,201,922.
            self.assertEqual(count("encoder."), 15781632)
            self.assertEqual(count("cls_heads."), 401945)
            self.assertEqual(count("reg_heads."), 5201922)
            self.assertEqual(len(tensors), 22 + 14 + 24)
            self.assertEqual(tensors["encoder.res2_conv3.net.0.kernel"].shape, (27 * 512, 512))
            self.assertEqual(tensors["encoder.res2_skip.net.0.kernel"].shape, (256, 512))
            self.assertEqual(tensors["encoder.conv1.net.0.bias"].shape, (1, 32))
            self.assertEqual(tensors["reg_heads.fc3.weight"].shape, (3, 1074))
            np.testing.assert_array_equal(tensors["encoder.conv4.net.0.kernel"],
                                          backbone["conv4.net.0.kernel"].float().numpy().reshape(27 * 128, 256))


class RefusalsTest(unittest.TestCase):
    """Every refusal exits 2, names the file and the key, and leaves no output behind."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.paths, cls.sds = save_small(cls.dir, 11)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def expect_refused(self, args, *needles):
        out = os.path.join(self.dir, "refused.llt")
        result = run_converter(*args, "--out", out)
        self.assertEqual(result.returncode, 2, result.stdout + result.stderr)
        for needle in needles:
            self.assertIn(str(needle), result.stderr)
        self.assertNotIn("Traceback", result.stderr)
        self.assertFalse(os.path.exists(out))
        self.assertEqual([f for f in os.listdir(self.dir) if ".tmp" in f], [])

    def with_changed(self, part, change):
        """Paths with `part` replaced by a changed copy of its state dict."""
        sd = dict(self.sds[part])
        change(sd)
        path = os.path.join(self.dir, f"changed_{part}.pth")
        torch.save(sd, path)
        return split_args(dict(self.paths, **{part: path})) + ["--mean", 0, 0, 0], path

    def test_missing_keys(self):
        for part, key in (("backbone", "res2_skip.net.0.bias"), ("cls", "norm2_l1.running_var"),
                          ("reg", "1c2.weight")):
            with self.subTest(key=key):
                args, path = self.with_changed(part, lambda sd: sd.pop(key))
                self.expect_refused(args, path, f"missing key '{key}'")

    def test_wrong_shapes(self):
        cases = [("backbone", "res1_conv2.net.0.kernel", torch.zeros(27, 5, 6)),  # a 3x3x3 kernel where 1x1 is
                 ("backbone", "conv3.net.0.kernel", torch.zeros(27, 4, 6)),      # Cin does not chain
                 ("cls", "conv1_l1.weight", torch.zeros(11, 8)),                  # != encoder width 9
                 ("cls", "norm1_l1.running_mean", torch.zeros(10)),
                 ("reg", "fc2.weight", torch.zeros(14, 28)),                      # transposed
                 ("reg", "res3_conv1.weight", torch.zeros(15, 15))]               # C != k + 9
        for part, key, value in cases:
            with self.subTest(key=key):
                args, path = self.with_changed(part, lambda sd: sd.__setitem__(key, value))
                self.expect_refused(args, path, f"key '{key}' has shape", "expected")

    def test_unexpected_key_and_bad_values(self):
        args, path = self.with_changed("cls", lambda sd: sd.__setitem__("conv4_l1.weight", torch.zeros(2, 2)))
        self.expect_refused(args, path, "unexpected key 'conv4_l1.weight'")
        nan = torch.full((SMALL_CLASSES,), float("nan"), dtype=torch.float16)
        args, path = self.with_changed("cls", lambda sd: sd.__setitem__("conv3_l1.bias", nan))
        self.expect_refused(args, path, "'conv3_l1.bias' holds NaN")
        args, path = self.with_changed("cls", lambda sd: sd.__setitem__("norm1_l1.running_var", -torch.ones(11)))
        self.expect_refused(args, path, "'norm1_l1.running_var' holds a negative variance")
        args, path = self.with_changed("reg", lambda sd: sd.__setitem__("2c0.weight", sd["0c0.weight"]))
        self.expect_refused(args, path, "missing key '2c0.bias'")  # 2c0.weight makes 3 blocks
        args, path = self.with_changed("reg", lambda sd: sd.__setitem__("5c0.weight", sd["0c0.weight"]))
        self.expect_refused(args, path, "head blocks [0, 1, 5] are not numbered")

    def test_files_that_are_not_checkpoints(self):
        text = os.path.join(self.dir, "notes.txt")
        with open(text, "w") as f:
            f.write("not a checkpoint\n")
        base = split_args(self.paths) + ["--mean", 0, 0, 0]
        self.expect_refused(split_args(dict(self.paths, cls=text)) + ["--mean", 0, 0, 0], text,
                            "not a PyTorch checkpoint")
        listed = os.path.join(self.dir, "list.pth")
        torch.save([torch.zeros(2)], listed)
        self.expect_refused(split_args(dict(self.paths, reg=listed)) + ["--mean", 0, 0, 0], listed,
                            "not a state dict")
        missing = os.path.join(self.dir, "nowhere.pth")
        self.expect_refused(split_args(dict(self.paths, backbone=missing)) + ["--mean", 0, 0, 0], missing,
                            "no such file")
        bad_mean = os.path.join(self.dir, "bad_pose_stats.txt")
        np.savetxt(bad_mean, np.array([1.0, 2.0]))
        self.expect_refused(split_args(self.paths) + ["--mean", bad_mean], bad_mean, "3 numbers")
        bad_centres = os.path.join(self.dir, "bad_cls_pose_stats.txt")
        np.savetxt(bad_centres, np.zeros((SMALL_CLASSES + 1, 3)))
        self.expect_refused(base + ["--centres", bad_centres], bad_centres, f"expected {SMALL_CLASSES} centres")
        self.expect_refused(base + ["--voxel-size", -1], "--voxel-size")
        result = run_converter(*base, "--out", os.path.join(self.dir, "no_dir", "model.llt"))
        self.assertEqual(result.returncode, 2)
        self.assertIn("no_dir", result.stderr)

    def test_merged_checkpoint_names_prefixed_keys(self):
        merged = {p + k: v for p, part in zip(convert_checkpoint.MERGED_PREFIXES, ("backbone", "cls", "reg"))
                  for k, v in self.sds[part].items()}
        merged.pop("cls_heads.conv3_l1.bias")
        merged["decoder.x"] = torch.zeros(1)
        path = os.path.join(self.dir, "merged_bad.pth")
        torch.save(merged, path)
        self.expect_refused(["--checkpoint", path, "--mean", 0, 0, 0], path, "unexpected key 'decoder.x'")
        merged.pop("decoder.x")
        torch.save(merged, path)
        self.expect_refused(["--checkpoint", path, "--mean", 0, 0, 0], path, "missing key 'cls_heads.conv3_l1.bias'")


class CommandLineTest(unittest.TestCase):
    """The real command line: exit status 0 on success, 2 and the key named on bad input."""

    def test_exit_codes(self):
        with tempfile.TemporaryDirectory() as dir:
            paths, sds = save_small(dir, 19)
            out = os.path.join(dir, "model.llt")
            ok = run_command_line(*split_args(paths), "--mean", 0, 0, 0, "--out", out)
            self.assertEqual(ok.returncode, 0, ok.stderr)
            self.assertIn("k = 5", ok.stdout)
            del sds["cls"]["conv2_l1.bias"]
            torch.save(sds["cls"], paths["cls"])
            os.remove(out)
            bad = run_command_line(*split_args(paths), "--mean", 0, 0, 0, "--out", out)
            self.assertEqual(bad.returncode, 2)
            self.assertIn(f"{paths['cls']}: missing key 'conv2_l1.bias'", bad.stderr)
            self.assertFalse(os.path.exists(out))
            usage = run_command_line("--cls", paths["cls"], "--mean", 0, 0, 0, "--out", out)
            self.assertEqual(usage.returncode, 2)
            self.assertIn("--backbone", usage.stderr)

    def test_help(self):
        result = run_command_line("--help")
        self.assertEqual(result.returncode, 0)
        for option in ("--backbone", "--checkpoint", "--fold-bn", "--flip-z", "--voxel-size", "--centres"):
            self.assertIn(option, result.stdout)


class InputsTest(unittest.TestCase):
    """What the converter accepts and what it records."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.paths, cls.sds = save_small(cls.dir, 13)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def convert(self, *args, name="model.llt"):
        out = os.path.join(self.dir, name)
        result = run_converter(*args, "--out", out)
        self.assertEqual(result.returncode, 0, result.stderr)
        meta, tensors = tensor_file.read(out)
        return meta, tensors, result

    def test_merged_state_dict_equals_split_files(self):
        merged = {p + k: v for p, part in zip(convert_checkpoint.MERGED_PREFIXES, ("backbone", "cls", "reg"))
                  for k, v in self.sds[part].items()}
        path = os.path.join(self.dir, "merged.pth")
        torch.save(merged, path)
        _, from_merged, _ = self.convert("--checkpoint", path, "--mean", 0, 0, 0, name="merged.llt")
        _, from_split, _ = self.convert(*split_args(self.paths), "--mean", 0, 0, 0, name="split.llt")
        self.assertEqual(list(from_merged), list(from_split))
        for key in from_split:
            np.testing.assert_array_equal(from_merged[key], from_split[key], err_msg=key)

    def test_fp16_widened_exactly_and_counters_dropped(self):
        meta, tensors, _ = self.convert(*split_args(self.paths), "--mean", 0, 0, 0)
        self.assertEqual(meta["imported"]["dtypes"], ["float16", "float32"])
        self.assertEqual(self.sds["cls"]["norm1_l1.num_batches_tracked"].dtype, torch.float16)
        self.assertFalse(any("num_batches_tracked" in k for k in tensors))
        for key, value in self.sds["reg"].items():
            self.assertEqual(tensors["reg_heads." + key].dtype, np.float32)
            np.testing.assert_array_equal(tensors["reg_heads." + key], value.float().numpy(), err_msg=key)
        np.testing.assert_array_equal(tensors["cls_heads.norm2_l1.running_var"],
                                      self.sds["cls"]["norm2_l1.running_var"].float().numpy())

    def test_fold_writes_an_exact_identity_batchnorm(self):
        _, tensors, _ = self.convert(*split_args(self.paths), "--mean", 0, 0, 0, "--fold-bn")
        for norm in ("norm1_l1", "norm2_l1"):
            var = tensors[f"cls_heads.{norm}.running_var"]
            # The exactness the C++ BatchNorm relies on: 1 / sqrt(var + eps) == 1 in fp32.
            self.assertTrue(np.all(np.float32(1) / np.sqrt(var + np.float32(1e-5)) == np.float32(1)))
            np.testing.assert_array_equal(tensors[f"cls_heads.{norm}.weight"], np.ones_like(var))
            np.testing.assert_array_equal(tensors[f"cls_heads.{norm}.running_mean"], np.zeros_like(var))

    def test_mean_and_centres_sources(self):
        stats = os.path.join(self.dir, "scene_pose_stats.txt")
        rc.write_pose_stats(stats, [-104.2947154, -381.4500483, 8.2326669])
        meta, _, result = self.convert(*split_args(self.paths), "--mean", stats)
        self.assertEqual(meta["mean"], [-104.2947154, -381.4500483, 8.2326669])
        self.assertIn("warning: no --centres", result.stderr)
        self.assertEqual(meta["centres"], [[0.0, 0.0, 0.0]] * SMALL_CLASSES)
        sgloc = os.path.join(self.dir, "sgloc_pose_stats.txt")  # a mean row then a std row
        np.savetxt(sgloc, np.array([[5735479.346501, 620014.382962, -108.0134516], [1.0, 2.0, 3.0]]), fmt="%8.7f")
        meta, _, _ = self.convert(*split_args(self.paths), "--mean", sgloc)
        self.assertEqual(meta["mean"], [5735479.346501, 620014.382962, -108.0134516])
        meta, _, _ = self.convert(*split_args(self.paths), "--mean", -1.5, 2, -300.25)
        self.assertEqual(meta["mean"], [-1.5, 2.0, -300.25])
        centres_file = os.path.join(self.dir, "scene_cls_pose_stats.txt")
        centres = np.arange(3 * SMALL_CLASSES, dtype=np.float64).reshape(SMALL_CLASSES, 3) - 7.25
        rc.write_centres(centres_file, centres)
        meta, _, result = self.convert(*split_args(self.paths), "--mean", 0, 0, 0, "--centres", centres_file)
        self.assertEqual(meta["centres"], centres.tolist())
        self.assertNotIn("warning", result.stderr)

    def test_voxel_flip_and_head_blocks_options(self):
        meta, _, _ = self.convert(*split_args(self.paths), "--mean", 0, 0, 0)
        self.assertEqual(meta["config"]["voxels"], {"voxel_size": 0.25, "flip_z": True})
        meta, _, _ = self.convert(*split_args(self.paths), "--mean", 0, 0, 0, "--voxel-size", 0.3, "--no-flip-z")
        self.assertEqual(meta["config"]["voxels"], {"voxel_size": float(np.float32(0.3)), "flip_z": False})
        paths, _ = save_small(self.dir, 17, blocks=3, prefix="three_")
        meta, tensors, _ = self.convert(*split_args(paths), "--mean", 0, 0, 0)
        self.assertEqual(meta["config"]["regressor"]["head_blocks"], 3)
        self.assertIn("reg_heads.2c2.bias", tensors)


if __name__ == "__main__":
    unittest.main()
