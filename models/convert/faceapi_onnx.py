"""Rebuild face-api's face recognition net (dlib's ResNet-29 face descriptor) as ONNX.

Why this exists: the dlib model reaches us only as tfjs weights inside the
@vladmandic/face-api npm package. The network is small and fixed (face-api's
faceRecognitionNet), so we write its graph directly: each conv's bias and
per-channel scale layer are folded into the conv, the downsampling residual
blocks average-pool the shortcut and zero-pad its channels (and, where the
conv output is one pixel short, the conv output's last row and column), as
face-api does. The input is an aligned 150x150 RGB face chip, NHWC float in
0..255; the graph subtracts the mean colour and divides by 255 itself. Output:
a 128-D descriptor per face. Deterministic bytes for pinned numpy/onnx.

usage: faceapi_onnx.py WEIGHTS_MANIFEST_JSON WEIGHTS_BIN OUT
"""

import json
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

MEAN_RGB = [122.782, 117.001, 104.298]


def load_weights(manifest_path, bin_path):
    with open(manifest_path) as f:
        manifest = json.load(f)
    with open(bin_path, "rb") as f:
        data = f.read()
    out, pos = {}, 0
    for group in manifest:
        for w in group["weights"]:
            n = int(np.prod(w["shape"]))
            q = w.get("quantization")
            if q:
                if q["dtype"] != "uint8":
                    raise SystemExit(f"{w['name']}: quantisation {q['dtype']} not handled")
                raw = np.frombuffer(data, np.uint8, n, pos).astype(np.float32)
                arr = raw * np.float32(q["scale"]) + np.float32(q["min"])
                pos += n
            else:
                arr = np.frombuffer(data, np.float32, n, pos).copy()
                pos += 4 * n
            out[w["name"]] = arr.reshape(w["shape"]).astype(np.float32)
    if pos != len(data):
        raise SystemExit(f"{bin_path}: read {pos} of {len(data)} bytes; manifest and weights disagree")
    return out


class Graph:
    def __init__(self, weights):
        self.w = weights
        self.nodes, self.inits = [], []
        self.count = 0

    def name(self, base):
        self.count += 1
        return f"{base}_{self.count}"

    def const(self, base, arr):
        n = self.name(base)
        self.inits.append(numpy_helper.from_array(np.ascontiguousarray(arr), n))
        return n

    def op(self, op, inputs, **attrs):
        out = self.name(op.lower())
        self.nodes.append(helper.make_node(op, inputs, [out], name=out, **attrs))
        return out

    def conv(self, x, prefix, stride, pad, relu):
        """tf conv2d + bias, then face-api's scale layer, folded into one ONNX Conv."""
        f = self.w[prefix + "/conv/filters"]  # [kh, kw, in, out]
        b = self.w[prefix + "/conv/bias"]
        s = self.w[prefix + "/scale/weights"]
        t = self.w[prefix + "/scale/biases"]
        k = f.transpose(3, 2, 0, 1) * s[:, None, None, None]
        bias = b * s + t
        kh = f.shape[0]
        p = kh // 2 if pad == "same" else 0
        y = self.op("Conv", [x, self.const(prefix + "/W", k), self.const(prefix + "/B", bias)],
                    kernel_shape=[kh, kh], strides=[stride, stride], pads=[p, p, p, p])
        return self.op("Relu", [y]) if relu else y

    def residual(self, x, prefix):
        y = self.conv(x, prefix + "/conv1", 1, "same", True)
        y = self.conv(y, prefix + "/conv2", 1, "same", False)
        return self.op("Relu", [self.op("Add", [y, x])])

    def residual_down(self, x, prefix, size_in, ch_in):
        y = self.conv(x, prefix + "/conv1", 2, "valid", True)
        y = self.conv(y, prefix + "/conv2", 1, "same", False)
        ch_out = self.w[prefix + "/conv2/conv/filters"].shape[3]
        conv_size = (size_in - 3) // 2 + 1
        pool_size = size_in // 2
        pooled = self.op("AveragePool", [x], kernel_shape=[2, 2], strides=[2, 2])
        if pool_size != conv_size:
            d = pool_size - conv_size
            y = self.op("Pad", [y, self.const("pads", np.array([0, 0, 0, 0, 0, 0, d, d], np.int64))])
        if ch_out != ch_in:
            pads = np.array([0, 0, 0, 0, 0, ch_out - ch_in, 0, 0], np.int64)
            pooled = self.op("Pad", [pooled, self.const("pads", pads)])
        return self.op("Relu", [self.op("Add", [pooled, y])]), pool_size, ch_out


def build(weights):
    g = Graph(weights)
    x = g.op("Transpose", ["rgb"], perm=[0, 3, 1, 2])
    x = g.op("Sub", [x, g.const("mean", np.array(MEAN_RGB, np.float32).reshape(1, 3, 1, 1))])
    x = g.op("Div", [x, g.const("range", np.array(255.0, np.float32))])
    x = g.conv(x, "conv32_down", 2, "valid", True)  # 150 -> 72
    x = g.op("MaxPool", [x], kernel_shape=[3, 3], strides=[2, 2])  # 72 -> 35
    size, ch = 35, 32
    for name in ("conv32_1", "conv32_2", "conv32_3"):
        x = g.residual(x, name)
    stages = [
        ("conv64_down", ["conv64_1", "conv64_2", "conv64_3"]),
        ("conv128_down", ["conv128_1", "conv128_2"]),
        ("conv256_down", ["conv256_1", "conv256_2"]),
        ("conv256_down_out", []),
    ]
    for down, blocks in stages:
        x, size, ch = g.residual_down(x, down, size, ch)
        for name in blocks:
            x = g.residual(x, name)
    x = g.op("ReduceMean", [x], axes=[2, 3], keepdims=0)
    x = g.op("MatMul", [x, g.const("fc", weights["fc"])])
    g.nodes.append(helper.make_node("Identity", [x], ["descriptor"], name="descriptor"))
    graph = helper.make_graph(
        g.nodes, "dlib_resnet29_face_descriptor",
        [helper.make_tensor_value_info("rgb", TensorProto.FLOAT, ["n", 150, 150, 3])],
        [helper.make_tensor_value_info("descriptor", TensorProto.FLOAT, ["n", 128])],
        g.inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)],
                              producer_name="tutor", producer_version="1")
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model


def main(manifest, weights_bin, out):
    model = build(load_weights(manifest, weights_bin))
    tmp = out + ".tmp"
    with open(tmp, "wb") as f:
        f.write(model.SerializeToString(deterministic=True))
    os.replace(tmp, out)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
