"""scripts/get_mocap against a local HTTP server holding a tiny fake set:
pinned URLs, sha256 per file, resume by Range, whole files only, offline help."""
from __future__ import annotations

import hashlib
import http.server
import importlib.machinery
import importlib.util
import json
import socket
import threading
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
COMMIT = "0123456789abcdef0123456789abcdef01234567"


def load_get_mocap():
    path = REPO / "scripts" / "get_mocap"
    loader = importlib.machinery.SourceFileLoader("get_mocap_script", str(path))
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


get_mocap = load_get_mocap()


class Server:
    """http.server in a thread serving `files` (URL path -> bytes), with Range
    support that can be switched off; records every request."""

    def __init__(self, files: dict[str, bytes], ranges: bool = True):
        self.files, self.ranges, self.log = files, ranges, []
        outer = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                data = outer.files.get(self.path)
                rng = self.headers.get("Range")
                outer.log.append((self.path, rng))
                if data is None:
                    self.send_error(404)
                    return
                start, status = 0, 200
                if rng and outer.ranges:
                    start, status = int(rng.split("=")[1].split("-")[0]), 206
                    if start >= len(data):
                        self.send_error(416)
                        return
                body = data[start:]
                self.send_response(status)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()


FAKE = {  # source path in the fake repository -> (destination, bytes)
    "takes/walk_01.bvh": ("fake/walk/walk_01.bvh", b"HIERARCHY\nROOT Hips\n" + b"0.1 " * 5000),
    "takes/turn 02.bvh": ("fake/turn/turn_02.bvh", b"HIERARCHY\nROOT Hips\n" + b"-2.5 " * 3000),
    "takes/hop.bvh": ("other/hop.bvh", b"HIERARCHY\nROOT Pelvis\n" + b"7 " * 100),
}


def manifest(tmp_path: Path, base_url: str, corrupt: str | None = None) -> Path:
    files = []
    for src, (dest, data) in FAKE.items():
        digest = hashlib.sha256(data + (b"x" if src == corrupt else b"")).hexdigest()
        files.append({"path": src, "dest": dest, "size": len(data), "sha256": digest})
    m = {"format": 1, "sources": [{"repository": "someone/fake-mocap", "commit": COMMIT,
                                   "base_url": f"{base_url}/someone/fake-mocap/{COMMIT}/",
                                   "home": f"https://example.invalid/someone/fake-mocap/tree/{COMMIT}",
                                   "files": files}]}
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(m))
    return path


def served():
    return {f"/someone/fake-mocap/{COMMIT}/" + src.replace(" ", "%20"): data for src, (_, data) in FAKE.items()}


def test_fetches_verifies_and_skips_what_is_there(tmp_path, capsys):
    dest = tmp_path / "mocap"
    with Server(served()) as server:
        m = manifest(tmp_path, server.url)
        assert get_mocap.main(["--dest", str(dest), "--manifest", str(m)]) == 0
        assert len(server.log) == 3
        for dest_rel, data in FAKE.values():
            assert (dest / dest_rel).read_bytes() == data
        assert not list(dest.rglob("*.part"))
        server.log.clear()
        assert get_mocap.main(["--dest", str(dest), "--manifest", str(m)]) == 0
        assert server.log == []  # every sha256 matched: nothing fetched again
    assert "3 of 3 files already present" in capsys.readouterr().out


@pytest.mark.parametrize("ranges", [True, False], ids=["range", "server-ignores-range"])
def test_resumes_a_partial_file(tmp_path, ranges):
    dest = tmp_path / "mocap"
    rel, data = FAKE["takes/walk_01.bvh"]
    part = dest / (rel + ".part")
    part.parent.mkdir(parents=True)
    part.write_bytes(data[:7000])
    with Server(served(), ranges=ranges) as server:
        m = manifest(tmp_path, server.url)
        assert get_mocap.main(["--dest", str(dest), "--manifest", str(m), "--only", "fake/walk"]) == 0
        assert server.log == [(f"/someone/fake-mocap/{COMMIT}/takes/walk_01.bvh", "bytes=7000-")]
    assert (dest / rel).read_bytes() == data
    assert not part.exists()


def test_wrong_checksum_keeps_nothing(tmp_path, capsys):
    dest = tmp_path / "mocap"
    with Server(served()) as server:
        m = manifest(tmp_path, server.url, corrupt="takes/hop.bvh")
        assert get_mocap.main(["--dest", str(dest), "--manifest", str(m)]) == 1
    err = capsys.readouterr().err
    assert "other/hop.bvh" in err and "sha256" in err
    assert not (dest / "other" / "hop.bvh").exists() and not (dest / "other" / "hop.bvh.part").exists()
    assert (dest / "fake/walk/walk_01.bvh").is_file()  # the good files are kept


def test_offline_says_what_to_download_by_hand(tmp_path, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    dest = tmp_path / "mocap"
    m = manifest(tmp_path, f"http://127.0.0.1:{port}")
    assert get_mocap.main(["--dest", str(dest), "--manifest", str(m), "--timeout", "5"]) == 1
    err = capsys.readouterr().err
    assert "offline" in err and "by hand" in err
    assert f"https://example.invalid/someone/fake-mocap/tree/{COMMIT}" in err and str(dest) in err
    assert not dest.exists() or not any(p.is_file() for p in dest.rglob("*"))
    assert get_mocap.main(["--dest", str(dest), "--manifest", str(m), "--list"]) == 1
    listed = capsys.readouterr().out
    assert f"http://127.0.0.1:{port}/someone/fake-mocap/{COMMIT}/takes/turn%2002.bvh\t{dest / 'fake/turn/turn_02.bvh'}" \
        in listed


def test_manifest_outside_destination_is_refused(tmp_path):
    m = tmp_path / "manifest.json"
    m.write_text(json.dumps({"format": 1, "sources": [{"repository": "a/b", "commit": COMMIT, "base_url": "http://x/",
                                                       "files": [{"path": "p", "dest": "../evil.bvh",
                                                                  "size": 1, "sha256": "0"}]}]}))
    with pytest.raises(SystemExit, match=r"files\[0\]\.dest '\.\./evil\.bvh' leaves the folder"):
        get_mocap.main(["--dest", str(tmp_path / "d"), "--manifest", str(m)])


def test_real_manifest_pins_every_file():
    sources = get_mocap.read_manifest(REPO / "data" / "mocap_manifest.json")
    files = [f for s in sources for f in s["files"]]
    assert len(files) >= 400
    for s in sources:
        assert len(s["commit"]) == 40 and s["commit"] in s["base_url"]
    assert all(len(f["sha256"]) == 64 and f["size"] > 0 for f in files)
    assert len({f["dest"] for f in files}) == len(files)
