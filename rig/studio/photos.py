"""Photographs in the studio's workspace: uploaded from a page, or already there.

An upload is trusted with nothing: it must be an image (JPEG, PNG or WebP), of at most
`MAX_UPLOAD` bytes and `MAX_SIDE` pixels a side, that Pillow decodes completely with its
decompression-bomb guard raised to an error. It is stored re-encoded (its orientation
applied, anything else the file carried dropped) in the workspace's `photos/` folder,
under a name the server chooses: the original name's letters and digits, then a digest
of the pixels (`photos/front-3f2a9c1d.jpg`). Any refusal is one line (`UserError`).

What the page may show is a workspace image (`photo_path`): a regular file with an image
suffix, inside the workspace, no larger than an upload may be.
"""
from __future__ import annotations

import hashlib
import io
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

from faces_base.errors import UserError
from faces_base.textfile import write_bytes_atomic
from rig.studio.workspace import Workspace

FOLDER = "photos"
MAX_UPLOAD = 25_000_000          # bytes (25 MB)
MAX_SIDE = 8000                  # pixels a side
#: Pillow's format -> the suffix its re-encoded file gets
FORMATS = {"JPEG": ".jpg", "PNG": ".png", "WEBP": ".png"}
SUFFIXES = (".jpg", ".jpeg", ".png", ".webp")
CONTENT_TYPES = {".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".png": "image/png", ".webp": "image/webp"}
MAX_STEM = 40


@dataclass(frozen=True)
class Photo:
    """A checked photograph: its workspace name and its size in pixels."""

    name: str
    width: int
    height: int


def decode(data: bytes, original_name: str = "upload"):
    """The decoded, upright image of an upload's bytes, or a one-line UserError saying why not."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    shown = _shown(original_name)
    if len(data) > MAX_UPLOAD:
        raise UserError(f"{shown}: {len(data)} bytes is more than the {MAX_UPLOAD} bytes (25 MB) a photograph may have")
    if not data:
        raise UserError(f"{shown}: the file is empty; a photograph (JPEG, PNG or WebP) is expected")
    with warnings.catch_warnings():
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        try:
            image = Image.open(io.BytesIO(data), formats=list(FORMATS))
            if image.format not in FORMATS:
                raise UserError(f"{shown}: a {image.format} image; a JPEG, PNG or WebP photograph is expected")
            width, height = image.size
            if width > MAX_SIDE or height > MAX_SIDE:
                raise UserError(f"{shown}: {width} x {height} pixels is larger than the {MAX_SIDE} pixels "
                                "a side a photograph may have")
            image.load()
            upright = ImageOps.exif_transpose(image)
        except (Image.DecompressionBombError, Image.DecompressionBombWarning):
            raise UserError(f"{shown}: refused, its pixels would take too much memory to decode "
                            "(a decompression bomb?)") from None
        except UnidentifiedImageError:
            raise UserError(f"{shown}: not an image; a JPEG, PNG or WebP photograph is expected") from None
        except (OSError, SyntaxError, ValueError, EOFError) as exc:
            raise UserError(f"{shown}: the image cannot be decoded ({str(exc).splitlines()[0][:120] or 'damaged'})"
                            ) from None
    return upright, image.format


def store_upload(workspace: Workspace, data: bytes, original_name: str) -> str:
    """Check an uploaded photograph and store it in the workspace; returns the name it was
    given there (the server's choice: `photos/STEM-DIGEST.jpg`)."""
    return store_photo(workspace, data, original_name).name


def store_photo(workspace: Workspace, data: bytes, original_name: str) -> Photo:
    """`store_upload`, saying the stored photograph's size as well."""
    image, fmt = decode(data, original_name)
    suffix = FORMATS[fmt]
    if suffix == ".jpg" and image.mode not in ("RGB", "L"):
        image = image.convert("RGB")
    elif suffix == ".png" and image.mode not in ("RGB", "RGBA", "L", "LA"):
        image = image.convert("RGBA" if "A" in image.getbands() or "transparency" in image.info else "RGB")
    out = io.BytesIO()
    if suffix == ".jpg":
        image.save(out, format="JPEG", quality=92)
    else:
        image.save(out, format="PNG")
    encoded = out.getvalue()
    digest = hashlib.sha256(image.tobytes()).hexdigest()[:10]
    name = f"{FOLDER}/{_stem(original_name)}-{digest}{suffix}"
    try:
        write_bytes_atomic(workspace.target(name), encoded, "photograph")
    except OSError as exc:
        raise UserError(f"{name}: cannot store the photograph: {exc.strerror}") from None
    return Photo(name, image.width, image.height)


def list_photos(workspace: Workspace) -> list[str]:
    """The workspace's photographs (any folder), relative names, sorted."""
    return workspace.listing(SUFFIXES)


def photo_path(workspace: Workspace, name: object) -> Path:
    """The file of a workspace photograph the page may be sent, or a UserError saying why not."""
    if not isinstance(name, str) or Path(name).suffix.lower() not in SUFFIXES:
        raise UserError(f"{str(name)[:60]}: not a photograph; a .jpg, .jpeg, .png or .webp file is expected")
    return workspace.file(name, "photograph", MAX_UPLOAD)


def photo(workspace: Workspace, name: object) -> Photo:
    """A workspace photograph, checked as an upload is, with its size in pixels."""
    path = photo_path(workspace, name)
    image, _ = decode(path.read_bytes(), str(name))
    return Photo(str(name), image.width, image.height)


def _stem(original_name: str) -> str:
    """The letters, digits, '-' and '_' of an original file name's stem (else 'photo')."""
    stem = Path(original_name.replace("\\", "/")).stem if isinstance(original_name, str) else ""
    stem = re.sub(r"[^A-Za-z0-9_-]+", "-", stem).strip("-_")[:MAX_STEM]
    return stem or "photo"


def _shown(original_name: str) -> str:
    """An original name as an error message may show it (one line, short)."""
    text = re.sub(r"[\x00-\x1f\x7f]", "?", str(original_name))[:60]
    return text or "upload"
