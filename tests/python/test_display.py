"""murk render --display HOST:PORT against a fake tev server on 127.0.0.1:
the message formats (CloseImage, CreateImage, UpdateImage with channel data,
little-endian, length-prefixed), tiles that assemble into exactly the EXR
written, and a viewer that is absent or goes away not failing the render."""
import json
import socket
import struct
import subprocess
import threading

import numpy as np
import pytest

murk = pytest.importorskip("murk")

SCENE = {
    "camera": {"position": [0, 0.5, 3], "look_at": [0, 0.3, 0], "fov": 45, "resolution": [150, 70]},
    "lights": [{"type": "environment", "radiance": 0.4}, {"type": "point", "position": [1, 2, 1], "intensity": 5}],
    "shapes": [{"type": "quad", "corner": [-2, 0, 2], "u": [4, 0, 0], "v": [0, 0, -4]},
               {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.4}],
    "media": [{"type": "homogeneous", "min": [-2, 0, -2], "max": [2, 1.5, 2], "sigma_s": 0.3}],
    "render": {"integrator": "path", "spp": 2, "max_depth": 4},
}


def _cstr(b, i):
    j = b.index(b"\0", i)
    return b[i:j].decode(), j + 1


def parse(msg):
    """One message (without its length prefix) -> dict."""
    kind = msg[0]
    if kind == 2:
        title, _ = _cstr(msg, 1)
        return {"type": "close", "title": title}
    if kind == 4:
        grab = msg[1]
        title, i = _cstr(msg, 2)
        w, h, n = struct.unpack_from("<iii", msg, i)
        i += 12
        names = []
        for _ in range(n):
            s, i = _cstr(msg, i)
            names.append(s)
        assert i == len(msg)
        return {"type": "create", "grab": grab, "title": title, "size": (w, h), "channels": names}
    if kind == 3:
        grab = msg[1]
        title, i = _cstr(msg, 2)
        ch, i = _cstr(msg, i)
        x, y, w, h = struct.unpack_from("<iiii", msg, i)
        i += 16
        assert len(msg) - i == 4 * w * h, (len(msg) - i, w, h)
        vals = np.frombuffer(msg[i:], dtype="<f4").reshape(h, w)
        return {"type": "update", "grab": grab, "title": title, "channel": ch, "rect": (x, y, w, h), "values": vals}
    raise AssertionError(f"unknown message type {kind}")


class FakeTev(threading.Thread):
    """Accepts one connection and records its messages; with hang_up_after=N
    it closes the connection after N messages (a viewer that goes away)."""

    def __init__(self, hang_up_after=None):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.sock.settimeout(60)
        self.port = self.sock.getsockname()[1]
        self.hang_up_after = hang_up_after
        self.messages = []
        self.start()

    def run(self):
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        conn.settimeout(60)
        buf = b""
        with conn:
            while True:
                try:
                    data = conn.recv(1 << 16)
                except OSError:
                    break
                if not data:
                    break
                buf += data
                while len(buf) >= 4:
                    (n,) = struct.unpack_from("<i", buf)
                    assert n >= 5
                    if len(buf) < n:
                        break
                    self.messages.append(parse(buf[4:n]))
                    buf = buf[n:]
                    if self.hang_up_after is not None and len(self.messages) >= self.hang_up_after:
                        return
            assert buf == b"", "a truncated message"

    def close(self):
        self.join(60)
        self.sock.close()


def render(murk_bin, tmp_path, port, scene=SCENE):
    sp = tmp_path / "s.json"
    sp.write_text(json.dumps(scene))
    out = tmp_path / "live.exr"
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(out), "--display", f"127.0.0.1:{port}",
                        "--threads", "2"], capture_output=True, text=True, timeout=300)
    return r, out


def test_display_streams_tiles_that_assemble_into_the_exr(murk_bin, tmp_path):
    tev = FakeTev()
    r, out = render(murk_bin, tmp_path, tev.port)
    assert r.returncode == 0, r.stderr
    tev.close()
    msgs = tev.messages
    assert msgs[0] == {"type": "close", "title": "live.exr"}
    assert msgs[1] == {"type": "create", "grab": 1, "title": "live.exr", "size": (150, 70), "channels": ["R", "G", "B"]}
    ups = msgs[2:]
    assert ups and all(m["type"] == "update" and m["title"] == "live.exr" for m in ups)
    img = np.full((70, 150, 3), np.nan, np.float32)
    for m in ups:
        x, y, w, h = m["rect"]
        assert 0 <= x and x + w <= 150 and 0 <= y and y + h <= 70 and w > 0 and h > 0
        img[y:y + h, x:x + w, "RGB".index(m["channel"])] = m["values"]
    rgb, _, _ = murk.read_exr(out)
    assert not np.isnan(img).any(), "some pixels were never sent"
    assert np.array_equal(img, rgb)  # the last update of every tile is the final image, bit for bit
    # Tiles are sent as they finish, not as one image at the end: more than
    # one tile per channel.
    assert len(ups) > 3


def test_display_absent_viewer_only_warns(murk_bin, tmp_path):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nobody listens there now
    r, out = render(murk_bin, tmp_path, port)
    assert r.returncode == 0, r.stderr
    assert "cannot connect" in r.stderr and out.exists()


def test_display_viewer_that_goes_away_does_not_fail_the_render(murk_bin, tmp_path):
    tev = FakeTev(hang_up_after=3)
    big = json.loads(json.dumps(SCENE))
    big["camera"]["resolution"] = [256, 192]
    r, out = render(murk_bin, tmp_path, tev.port, big)
    tev.close()
    assert r.returncode == 0, r.stderr
    assert out.exists()
    assert len(tev.messages) == 3


def test_display_bad_address_is_a_usage_error(murk_bin, tmp_path):
    sp = tmp_path / "s.json"
    sp.write_text(json.dumps(SCENE))
    r = subprocess.run([murk_bin, "render", str(sp), "-o", str(tmp_path / "x.exr"), "--display", "nocolon"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "HOST:PORT" in r.stderr
