"""Python reader and writer of LightLoc-VK tensor files (docs/checkpoint.md; the C++ side is
ops/tensor/tensor_file.{h,cpp}): magic "LLVKTNSR", u32 version 1, u64 metadata size, JSON metadata,
u32 tensor count, per tensor (u32 name size, name, u32 dtype, u32 rank, u64 dims, u64 data size,
data), then a zlib CRC-32 of every byte before it; all integers little-endian.

Only numpy and the standard library, so that tools and tests share one implementation.
"""
import json
import os
import struct
import zlib

import numpy as np

MAGIC = b"LLVKTNSR"
VERSION = 1
# dtype codes of ops::DType and the numpy dtype each one is stored as.
DTYPES = {0: np.dtype("<f4"), 1: np.dtype("<i4"), 2: np.dtype("<u4")}
CODES = {dtype: code for code, dtype in DTYPES.items()}


class TensorFileError(Exception):
    """A file that is not a valid tensor file; the message names the file and the field."""


def encode(metadata, tensors):
    """The bytes of a tensor file holding `metadata` (a JSON-able dict) and `tensors`, a list of
    (name, numpy array) pairs in file order; arrays must be float32, int32 or uint32."""
    out = bytearray(MAGIC)
    meta = json.dumps(metadata).encode("utf-8")
    out += struct.pack("<IQ", VERSION, len(meta)) + meta
    out += struct.pack("<I", len(tensors))
    for name, array in tensors:
        array = np.ascontiguousarray(array)
        dtype = array.dtype.newbyteorder("<")
        if dtype not in CODES:
            raise ValueError(f"tensor '{name}': dtype {array.dtype} cannot be stored (fp32, int32, uint32 only)")
        data = array.astype(dtype, copy=False).tobytes()
        encoded_name = name.encode("utf-8")
        out += struct.pack("<I", len(encoded_name)) + encoded_name
        out += struct.pack("<II", CODES[dtype], array.ndim)
        out += struct.pack(f"<{array.ndim}Q", *array.shape)
        out += struct.pack("<Q", len(data)) + data
    out += struct.pack("<I", zlib.crc32(out) & 0xFFFFFFFF)
    return bytes(out)


def write(path, metadata, tensors):
    """Writes a tensor file atomically: to <path>.tmp<pid>, fsync, then os.replace, so that a crash
    leaves the old file or the new one, never a torn one."""
    payload = encode(metadata, tensors)
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def read(path):
    """Reads and verifies a tensor file; returns (metadata, dict name -> numpy array in file order).
    Raises TensorFileError naming the file for a foreign, corrupt or truncated file."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < len(MAGIC) + 4 or data[: len(MAGIC)] != MAGIC:
        raise TensorFileError(f"{path}: not a LightLoc-VK tensor file (bad magic)")
    if zlib.crc32(data[:-4]) & 0xFFFFFFFF != struct.unpack("<I", data[-4:])[0]:
        raise TensorFileError(f"{path}: checksum mismatch: the file is corrupt or truncated")
    pos = len(MAGIC)

    def take(n, field):
        nonlocal pos
        if pos + n > len(data) - 4:
            raise TensorFileError(f"{path}: truncated file: field '{field}' runs past the end")
        chunk = data[pos : pos + n]
        pos += n
        return chunk

    version, meta_size = struct.unpack("<IQ", take(12, "version"))
    if version != VERSION:
        raise TensorFileError(f"{path}: tensor file version {version} is not supported (expected {VERSION})")
    metadata = json.loads(take(meta_size, "metadata").decode("utf-8"))
    (count,) = struct.unpack("<I", take(4, "tensor count"))
    tensors = {}
    for _ in range(count):
        (name_size,) = struct.unpack("<I", take(4, "name size"))
        name = take(name_size, "name").decode("utf-8")
        code, rank = struct.unpack("<II", take(8, f"{name} dtype"))
        if code not in DTYPES:
            raise TensorFileError(f"{path}: tensor '{name}' has unknown dtype code {code}")
        shape = struct.unpack(f"<{rank}Q", take(8 * rank, f"{name} dims"))
        (size,) = struct.unpack("<Q", take(8, f"{name} data size"))
        if size != int(np.prod(shape, dtype=np.uint64)) * DTYPES[code].itemsize:
            raise TensorFileError(f"{path}: tensor '{name}': data size {size} does not match shape {list(shape)}")
        tensors[name] = np.frombuffer(take(size, f"{name} data"), dtype=DTYPES[code]).reshape(shape).copy()
    if pos != len(data) - 4:
        raise TensorFileError(f"{path}: {len(data) - 4 - pos} trailing bytes after the last tensor")
    return metadata, tensors
