"""Writing a dataset's shards so they are byte-identical from run to run: the samples of
shard i are always k = i*S .. i*S+S-1, and files carry no clock or owner.

- webdataset: DIR/train/shard-000000.tar, members `KEY.png`, `KEY.mask.png`,
  `KEY.depth.npy`, `KEY.normals.png`, `KEY.json` (the webdataset library and Hugging Face
  `load_dataset("webdataset", ...)` read them as they are).
- parquet: DIR/train/shard-000000.parquet, one row per sample: `image`, `mask` and
  `normals` as Hugging Face Image structs ({bytes, path}), `depth` (the .npy bytes), the
  `AUxx_r` / `AUxx_c` columns, `expression`, `head` and `labels` (the JSON), with the
  Hugging Face features in the schema's metadata.
- imagefolder: DIR/train/KEY.png with DIR/train/metadata.jsonl (a `file_name` column,
  the labels, and the paths of the maps in DIR/maps/) for `load_dataset("imagefolder")`.
"""
from __future__ import annotations

import io
import json
import tarfile
from pathlib import Path

from rig.farm.files import sha256_bytes, write_atomic

FORMATS = ("webdataset", "parquet", "imagefolder")
MAPS = ("mask.png", "depth.npy", "normals.png")


def sample_key(k: int) -> str:
    return f"{k:08d}"


def shard_name(i: int) -> str:
    return f"shard-{i:06d}"


def tar_bytes(members: list[tuple[str, bytes]]) -> bytes:
    """A tar archive of (name, data) in the given order, with fixed mtime, owner and mode."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w", format=tarfile.USTAR_FORMAT) as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            info.mtime = 0
            info.mode = 0o644
            info.uid = info.gid = 0
            info.uname = info.gname = ""
            tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def metadata_row(key: str, labels: dict) -> dict:
    """One imagefolder metadata.jsonl row: flat AU columns first, then the nested labels."""
    row = {"file_name": f"{key}.png"}
    row.update(labels["aus"])
    row.update({k: v for k, v in labels.items() if k != "aus"})
    row.update({m.split(".")[0] + "_file": f"../maps/{key}.{m}" for m in MAPS})
    return row


def write_shard(out: Path, fmt: str, shard: int, indices: list[int], records: list[dict[str, bytes]]) -> dict[str, str]:
    """Write one finished shard; returns {relative path: sha256} of the files written."""
    written: dict[str, str] = {}

    def put(rel: str, data: bytes) -> None:
        write_atomic(out / rel, data)
        written[rel] = sha256_bytes(data)

    if fmt == "webdataset":
        members = []
        for k, record in zip(indices, records):
            key = sample_key(k)
            members += [(f"{key}.{suffix}", record[suffix]) for suffix in sorted(record)]
        put(f"train/{shard_name(shard)}.tar", tar_bytes(members))
        return written
    if fmt == "parquet":
        put(f"train/{shard_name(shard)}.parquet", parquet_bytes(indices, records))
        return written
    rows = []
    for k, record in zip(indices, records):
        key = sample_key(k)
        put(f"train/{key}.png", record["png"])
        for m in MAPS:
            put(f"maps/{key}.{m}", record[m])
        rows.append(json.dumps(metadata_row(key, json.loads(record["json"])), sort_keys=False,
                               separators=(",", ":")))
    put(f"parts/{shard_name(shard)}.jsonl", ("\n".join(rows) + "\n").encode("utf-8"))
    return written


def finish_imagefolder(out: Path, shards: int) -> None:
    """train/metadata.jsonl: every shard's rows in sample order."""
    data = b"".join((out / "parts" / f"{shard_name(i)}.jsonl").read_bytes() for i in range(shards))
    write_atomic(out / "train" / "metadata.jsonl", data)


def parquet_bytes(indices: list[int], records: list[dict[str, bytes]]) -> bytes:
    """One shard as a Parquet file Hugging Face `datasets` reads with its image columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    labels = [json.loads(r["json"]) for r in records]
    keys = [sample_key(k) for k in indices]
    columns: dict[str, list] = {"key": keys}
    for column, suffix in (("image", "png"), ("mask", "mask.png"), ("normals", "normals.png")):
        columns[column] = [{"bytes": r[suffix], "path": f"{key}.{suffix}"} for key, r in zip(keys, records)]
    columns["depth"] = [r["depth.npy"] for r in records]
    au_columns = list(labels[0]["aus"]) if labels else []
    for column in au_columns:
        columns[column] = [label["aus"][column] for label in labels]
    columns["expression"] = [label["expression"] for label in labels]
    columns["head"] = [label["head"] for label in labels]
    columns["labels"] = [r["json"].decode("utf-8") for r in records]
    image = {"_type": "Image"}
    features = {"key": {"dtype": "string", "_type": "Value"}, "image": image, "mask": image, "normals": image,
                "depth": {"dtype": "binary", "_type": "Value"}}
    for column in au_columns:
        features[column] = {"dtype": "int64" if column.endswith("_c") else "float64", "_type": "Value"}
    for column in ("expression", "head", "labels"):
        features[column] = {"dtype": "string", "_type": "Value"}
    image_type = pa.struct([("bytes", pa.binary()), ("path", pa.string())])
    types = {"image": image_type, "mask": image_type, "normals": image_type, "depth": pa.binary(),
             **{c: (pa.int64() if c.endswith("_c") else pa.float64()) for c in au_columns}}
    table = pa.table({name: pa.array(values, type=types.get(name, pa.string())) for name, values in columns.items()})
    table = table.replace_schema_metadata({"huggingface": json.dumps({"info": {"features": features}})})
    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd")
    return buffer.getvalue()
