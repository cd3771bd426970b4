"""Photographs in the studio: uploads checked and stored under the server's name, refusals in one line."""
from __future__ import annotations

import io
import json
import struct
import urllib.error
import urllib.request
import zlib

import numpy as np
import pytest
from PIL import Image

from faces_base.errors import UserError
from rig.studio import photos
from rig.studio.workspace import Workspace


def image_bytes(size=(64, 48), fmt="PNG", color=(200, 120, 40)) -> bytes:
    out = io.BytesIO()
    Image.new("RGB", size, color).save(out, format=fmt)
    return out.getvalue()


def png_claiming(width: int, height: int) -> bytes:
    """A small PNG whose header claims `width` x `height` pixels (a decompression bomb's shape)."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 1024))
            + chunk(b"IEND", b""))


@pytest.fixture
def workspace(tmp_path) -> Workspace:
    return Workspace(tmp_path)


def test_an_upload_is_stored_in_photos_under_a_name_the_server_chooses(workspace):
    data = image_bytes(fmt="JPEG")
    name = photos.store_upload(workspace, data, "../../etc/My Front Photo!.JPG")
    assert name.startswith("photos/My-Front-Photo-") and name.endswith(".jpg")
    stored = workspace.root / name
    assert stored.is_file() and workspace.root in stored.resolve().parents
    with Image.open(stored) as image:
        assert image.size == (64, 48) and image.format == "JPEG"
    assert photos.list_photos(workspace) == [name]
    assert photos.photo(workspace, name) == photos.Photo(name, 64, 48)
    # the same pixels again: the same name, one file
    assert photos.store_upload(workspace, data, "My Front Photo!.JPG") == name
    assert len(list((workspace.root / "photos").iterdir())) == 1


def test_a_png_stays_a_png_and_a_webp_becomes_one(workspace):
    assert photos.store_upload(workspace, image_bytes(fmt="PNG"), "side.png").endswith(".png")
    name = photos.store_upload(workspace, image_bytes(fmt="WEBP", color=(1, 2, 3)), "x.webp")
    assert name.endswith(".png") and Image.open(workspace.root / name).format == "PNG"


def test_the_orientation_a_camera_recorded_is_applied(workspace):
    image = Image.new("RGB", (60, 20), (10, 200, 10))
    exif = Image.Exif()
    exif[0x0112] = 6                               # rotate 90 degrees to show upright
    out = io.BytesIO()
    image.save(out, format="JPEG", exif=exif)
    name = photos.store_upload(workspace, out.getvalue(), "phone.jpg")
    assert photos.photo(workspace, name).width == 20 and photos.photo(workspace, name).height == 60


@pytest.mark.parametrize("data, expected", [
    (b"", "empty"),
    (b"#!/bin/sh\nrm -rf /\n", "not an image"),
    (b"<svg xmlns='http://www.w3.org/2000/svg'/>", "not an image"),
    (image_bytes(fmt="GIF"), "not an image"),
    (image_bytes(fmt="PNG")[:-30], "cannot be decoded"),
    (png_claiming(8001, 10), "larger than the 8000 pixels"),
    (png_claiming(40_000, 40_000), "decompression bomb"),
    (b"\xff\xd8" + b"\0" * (photos.MAX_UPLOAD + 1), "25 MB"),
])
def test_refusals_are_one_line_and_store_nothing(workspace, data, expected):
    with pytest.raises(UserError) as caught:
        photos.store_upload(workspace, data, "evil.png")
    message = str(caught.value)
    assert expected in message and "\n" not in message and message.startswith("evil.png:")
    assert not (workspace.root / "photos").exists()


def test_a_bomb_within_the_side_limit_is_refused_by_pillows_guard(workspace, monkeypatch):
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100 * 100)
    with pytest.raises(UserError, match="decompression bomb"):
        photos.store_upload(workspace, image_bytes(size=(150, 150)), "b.png")


def test_only_workspace_images_are_shown(workspace, tmp_path):
    (workspace.root / "notes.txt").write_text("hello")
    for name in ("notes.txt", "../outside.png", "/etc/passwd.png", "missing.png"):
        with pytest.raises(UserError):
            photos.photo_path(workspace, name)


# ---------------------------------------------------------------- over HTTP
@pytest.fixture
def server(tmp_path):
    from studio_support import start_studio

    thread = start_studio(tmp_path)
    yield thread
    thread.close()


def post(server, data: bytes, name="front.png", origin=True):
    base = f"http://127.0.0.1:{server.port}"
    headers = {"Content-Type": "application/octet-stream"}
    if origin:
        headers["Origin"] = base
    request = urllib.request.Request(f"{base}/photos?name={name}", data=data, headers=headers, method="POST")
    try:
        with urllib.request.urlopen(request, timeout=30) as reply:
            return reply.status, json.loads(reply.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_the_page_uploads_lists_and_fetches_a_photograph(server, tmp_path):
    status, reply = post(server, image_bytes(size=(80, 60)))
    assert status == 200 and reply["width"] == 80 and reply["height"] == 60
    base = f"http://127.0.0.1:{server.port}"
    with urllib.request.urlopen(f"{base}/photos", timeout=30) as listing:
        assert json.loads(listing.read())["photos"] == [reply["name"]]
    with urllib.request.urlopen(f"{base}/photo?name={reply['name']}", timeout=30) as got:
        assert got.headers["Content-Type"] == "image/png"
        assert np.asarray(Image.open(io.BytesIO(got.read()))).shape == (60, 80, 3)
    with pytest.raises(urllib.error.HTTPError) as caught:
        urllib.request.urlopen(f"{base}/photo?name=../../etc/passwd", timeout=30)
    assert caught.value.code == 404


def test_http_refusals(server, tmp_path):
    status, reply = post(server, b"not an image at all")
    assert status == 400 and "not an image" in reply["error"]
    status, reply = post(server, png_claiming(50_000, 50_000))
    assert status == 400 and "decompression bomb" in reply["error"]
    status, reply = post(server, b"\0" * (photos.MAX_UPLOAD + 10))
    assert status == 413 and "25 MB" in reply["error"]
    status, reply = post(server, image_bytes(), origin=False)          # a form posted from elsewhere
    assert status == 403
    assert not (tmp_path / "photos").exists()
