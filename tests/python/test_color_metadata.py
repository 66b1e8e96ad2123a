"""Colour metadata in EXR output (chromaticities + murk:colorspace) and the
Jupyter preview of RenderResult (_repr_png_, tone-mapped like --preview)."""
import json
import struct
import subprocess
import zlib

import numpy as np
import pytest

murk = pytest.importorskip("murk")

SCENE = {
    "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [20, 14]},
    "lights": [{"type": "environment", "radiance": [0.2, 0.9, 3.0]}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.6}],
    "render": {"integrator": "path", "spp": 2},
}

REC709_D65 = [0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290]


def _floats(text):
    return [float(x) for x in text.replace(",", " ").replace("(", " ").replace(")", " ").split()]


def test_cli_exr_has_chromaticities_and_colorspace(tmp_path, murk_bin):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    out = tmp_path / "o.exr"
    subprocess.run([murk_bin, "render", str(scene), "-o", str(out), "-q"], check=True)
    _, _, meta = murk.read_exr(out)
    assert meta["murk:colorspace"] == "lin_rec709_srgb"
    assert np.allclose(_floats(meta["chromaticities"]), REC709_D65, atol=1e-6), meta["chromaticities"]


def test_python_write_exr_has_chromaticities(tmp_path):
    p = tmp_path / "x.exr"
    murk.write_exr(p, np.zeros((3, 4, 3), np.float32))
    _, _, meta = murk.read_exr(p)
    assert meta["murk:colorspace"] == "lin_rec709_srgb"
    assert np.allclose(_floats(meta["chromaticities"]), REC709_D65, atol=1e-6)


def _decode_png(data):
    """Minimal decoder for the PNGs _repr_png_ writes (8-bit RGB, filter 0)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w, h = 8, b"", None, None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert (depth, ctype) == (8, 2)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    rows = np.frombuffer(raw, np.uint8).reshape(h, 1 + 3 * w)
    assert (rows[:, 0] == 0).all()
    return rows[:, 1:].reshape(h, w, 3)


def test_repr_png_matches_cli_preview_tone_mapping(tmp_path):
    res = murk.render(murk.Scene.from_dict(SCENE))
    png = res._repr_png_()
    mine = _decode_png(png)
    assert mine.shape == (14, 20, 3)
    # The library's PNG writer (what --preview uses) on the same pixels.
    ref_path = tmp_path / "ref.png"
    murk.write_exr(ref_path, res.beauty)
    ref, _, _ = murk.read_exr(ref_path)
    ref8 = np.round(ref * 255).astype(int)
    assert np.abs(mine.astype(int) - ref8).max() <= 1
    # Values above 1 clamp to white; the blue-lit sphere edge is saturated in B.
    assert mine[..., 2].max() == 255 and mine[..., 0].max() < 255
