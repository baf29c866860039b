"""Convert a CTranslate2 Whisper model (faster-whisper layout) to whisper.cpp's ggml file.

Why this exists: no registry package ships a ggml Whisper model, but some ship
CTranslate2 fp16 ones, and the two hold the same tensors under other names
(CTranslate2 fuses the q/k/v projections; whisper.cpp keeps them apart and has
no key bias). The mel filter bank and the BPE vocabulary come from the
openai-whisper source distribution. Standard library only (no numpy), so it
runs on any python3; the output is byte-for-byte reproducible.

usage: whisper_ct2.py MODEL_BIN [MODEL_BIN_PART...] MEL_FILTERS_NPZ TIKTOKEN OUT

Several model files are the parts of one model.bin, concatenated in order.
"""

import base64
import os
import re
import io
import struct
import sys
import zipfile
from array import array

F16, F32 = 1, 0


def read_ct2(parts):
    """Variables of a CTranslate2 model.bin: name -> (dims, dtype id, raw bytes)."""
    data = b""
    for part in parts:
        with open(part, "rb") as f:
            data += f.read()
    path = parts[0]
    pos = 0

    def take(fmt):
        nonlocal pos
        vals = struct.unpack_from("<" + fmt, data, pos)
        pos += struct.calcsize("<" + fmt)
        return vals

    def string():
        nonlocal pos
        (n,) = take("H")
        s = data[pos : pos + n - 1].decode("utf-8")
        pos += n
        return s

    (version,) = take("I")
    if version != 6:
        raise SystemExit(f"{path}: CTranslate2 binary version {version}, expected 6")
    spec = string()
    if spec != "WhisperSpec":
        raise SystemExit(f"{path}: model spec {spec!r}, expected WhisperSpec")
    take("I")  # spec revision
    (count,) = take("I")
    out = {}
    for _ in range(count):
        name = string()
        (rank,) = take("B")
        dims = take("I" * rank) if rank else ()
        (dtype,) = take("B")
        (nbytes,) = take("I")
        out[name] = (tuple(dims), dtype, data[pos : pos + nbytes])
        pos += nbytes
    return out


def read_npy_from_npz(path, key):
    """One float32 2-D array from an .npz (a zip of .npy files): (rows, cols, floats)."""
    with zipfile.ZipFile(path) as z:
        raw = z.read(key + ".npy")
    if raw[:6] != b"\x93NUMPY":
        raise SystemExit(f"{path}:{key}: not an .npy array")
    major = raw[6]
    if major == 1:
        (hlen,) = struct.unpack_from("<H", raw, 8)
        start = 10
    else:
        (hlen,) = struct.unpack_from("<I", raw, 8)
        start = 12
    header = raw[start : start + hlen].decode("latin1")
    header_dict = eval(header, {"__builtins__": {}}, {"True": True, "False": False})
    if header_dict["descr"] not in ("<f4", "=f4") or header_dict["fortran_order"]:
        raise SystemExit(f"{path}:{key}: expected little-endian float32 in C order")
    rows, cols = header_dict["shape"]
    floats = array("f")
    floats.frombytes(raw[start + hlen :])
    assert len(floats) == rows * cols
    return rows, cols, floats


def f16_to_f32(raw):
    n = len(raw) // 2
    return array("f", struct.unpack(f"<{n}e", raw)).tobytes()


def main(model_parts, mel_npz, tiktoken, out_path):
    model_bin = model_parts[0]
    v = read_ct2(model_parts)
    emb_dims = v["decoder/embeddings/weight"][0]
    n_vocab, n_text_state = emb_dims
    n_audio_ctx, n_audio_state = v["encoder/position_encodings/encodings"][0]
    n_text_ctx = v["decoder/position_encodings/encodings"][0][0]
    n_mels = v["encoder/conv1/weight"][0][1]
    n_audio_layer = len({k.split("/")[1] for k in v if re.match(r"encoder/layer_\d+/", k)})
    n_text_layer = len({k.split("/")[1] for k in v if re.match(r"decoder/layer_\d+/", k)})

    def scalar_int(name):
        dims, dtype, raw = v[name]
        return struct.unpack("<" + {2: "h", 3: "i"}.get(dtype, "h"), raw)[0]

    n_audio_head = scalar_int("encoder/num_heads")
    n_text_head = scalar_int("decoder/num_heads")

    for name, (dims, dtype, raw) in v.items():
        if len(dims) >= 1 and dtype != 4:
            raise SystemExit(f"{model_bin}: tensor {name} has dtype {dtype}, expected fp16")

    rows, cols, mel = read_npy_from_npz(mel_npz, f"mel_{n_mels}")

    with open(tiktoken, "rb") as f:
        tokens = [base64.b64decode(line.split()[0]) for line in f.read().splitlines() if line]

    buf = io.BytesIO()
    w = buf.write
    w(struct.pack("<i", 0x67676D6C))
    for x in (n_vocab, n_audio_ctx, n_audio_state, n_audio_head, n_audio_layer,
              n_text_ctx, n_text_state, n_text_head, n_text_layer, n_mels, 1):
        w(struct.pack("<i", x))
    w(struct.pack("<ii", rows, cols))
    w(mel.tobytes())
    w(struct.pack("<i", len(tokens)))
    for t in tokens:
        w(struct.pack("<i", len(t)))
        w(t)

    def tensor(name, dims, raw, to_f32=False):
        if to_f32:
            raw = f16_to_f32(raw)
        ftype = F32 if to_f32 else F16
        enc = name.encode("utf-8")
        w(struct.pack("<iii", len(dims), len(enc), ftype))
        for d in reversed(dims):
            w(struct.pack("<i", d))
        w(enc)
        w(raw)

    def plain(ct2, ggml, small=None):
        dims, _, raw = v[ct2]
        tensor(ggml, dims, raw, to_f32=(len(dims) < 2 if small is None else small))

    def split(ct2_prefix, ggml_names):
        """A fused projection, cut row-wise into len(ggml_names) parts; None drops a part's bias."""
        wdims, _, wraw = v[ct2_prefix + "/weight"]
        bdims, _, braw = v[ct2_prefix + "/bias"]
        parts = len(ggml_names)
        rows_each = wdims[0] // parts
        wstep, bstep = rows_each * wdims[1] * 2, rows_each * 2
        for i, (name, keep_bias) in enumerate(ggml_names):
            tensor(name + ".weight", (rows_each, wdims[1]), wraw[i * wstep : (i + 1) * wstep])
            if keep_bias:
                tensor(name + ".bias", (rows_each,), braw[i * bstep : (i + 1) * bstep], True)

    def linear(ct2, ggml):
        plain(ct2 + "/weight", ggml + ".weight")
        plain(ct2 + "/bias", ggml + ".bias")

    def norm(ct2, ggml):
        plain(ct2 + "/gamma", ggml + ".weight")
        plain(ct2 + "/beta", ggml + ".bias")

    for conv in ("conv1", "conv2"):
        plain(f"encoder/{conv}/weight", f"encoder.{conv}.weight")
        dims, _, raw = v[f"encoder/{conv}/bias"]
        tensor(f"encoder.{conv}.bias", (dims[0], 1), raw, True)
    plain("encoder/position_encodings/encodings", "encoder.positional_embedding", True)
    for i in range(n_audio_layer):
        c, g = f"encoder/layer_{i}", f"encoder.blocks.{i}"
        norm(c + "/self_attention/layer_norm", g + ".attn_ln")
        split(c + "/self_attention/linear_0",
              [(g + ".attn.query", True), (g + ".attn.key", False), (g + ".attn.value", True)])
        linear(c + "/self_attention/linear_1", g + ".attn.out")
        norm(c + "/ffn/layer_norm", g + ".mlp_ln")
        linear(c + "/ffn/linear_0", g + ".mlp.0")
        linear(c + "/ffn/linear_1", g + ".mlp.2")
    norm("encoder/layer_norm", "encoder.ln_post")

    plain("decoder/embeddings/weight", "decoder.token_embedding.weight")
    plain("decoder/position_encodings/encodings", "decoder.positional_embedding", True)
    for i in range(n_text_layer):
        c, g = f"decoder/layer_{i}", f"decoder.blocks.{i}"
        norm(c + "/self_attention/layer_norm", g + ".attn_ln")
        split(c + "/self_attention/linear_0",
              [(g + ".attn.query", True), (g + ".attn.key", False), (g + ".attn.value", True)])
        linear(c + "/self_attention/linear_1", g + ".attn.out")
        norm(c + "/attention/layer_norm", g + ".cross_attn_ln")
        linear(c + "/attention/linear_0", g + ".cross_attn.query")
        split(c + "/attention/linear_1",
              [(g + ".cross_attn.key", False), (g + ".cross_attn.value", True)])
        linear(c + "/attention/linear_2", g + ".cross_attn.out")
        norm(c + "/ffn/layer_norm", g + ".mlp_ln")
        linear(c + "/ffn/linear_0", g + ".mlp.0")
        linear(c + "/ffn/linear_1", g + ".mlp.2")
    norm("decoder/layer_norm", "decoder.ln")

    tmp = out_path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
    os.replace(tmp, out_path)


if __name__ == "__main__":
    if len(sys.argv) < 5:
        raise SystemExit(__doc__)
    main(sys.argv[1:-3], *sys.argv[-3:])
