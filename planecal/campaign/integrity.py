"""Records that check themselves on read: a seal (format version and sha256) on every record.

A campaign record (``stages/<stage>.json``, ``contacts/<stem>.json``, ``validation/<stem>.json``,
``campaign.json``) is written with a ``"seal"``: the record format, the sha256 of its content
and the size and sha256 of the files it vouches for (a contact's time series, the files a stage
wrote). A reader that finds a record that is not JSON, whose content or files do not match its
seal, or of a format it cannot read raises `CorruptRecord`, naming the file: ``--resume``
computes again what depends on it (with a `CorruptWarning`), any other reader stops with one
line. Records written before the seal (format 0, no ``"seal"``) are read as they are.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

from planecal.core.errors import DataError
from planecal.core.jsonio import file_digest, to_jsonable

RECORD_FORMAT = 1
"""Format of a sealed record; a reader refuses a newer one."""
SEAL = "seal"
"""The key of a record's seal."""


class CorruptRecord(DataError):
    """A campaign file that cannot be trusted: unreadable, not what its seal says, or newer.

    Attributes:
        path: the file.
        reason: what is wrong with it (a few words).
    """

    def __init__(self, path: str | Path, reason: str):
        super().__init__(f"{path} is corrupt ({reason})")
        self.path, self.reason = Path(path), reason


class CorruptWarning(UserWarning):
    """A corrupt record or file of a campaign folder was found and is computed again."""


def _content_sha256(body: dict, files: dict) -> str:
    text = json.dumps([RECORD_FORMAT, body, files], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def sealed(obj: dict, root: Path, files: Sequence[str] = ()) -> dict:
    """``obj`` (JSON types) with its seal: the sha256 of its content and of ``files`` (paths
    relative to ``root``, those that exist)."""
    body = to_jsonable(obj)
    if SEAL in body:
        raise ValueError(f"a record to seal has a {SEAL!r} key already")
    vouched = {rel: file_digest(root / rel) for rel in files if (root / rel).is_file()}
    seal = {"format": RECORD_FORMAT, "sha256": _content_sha256(body, vouched)}
    if vouched:
        seal["files"] = vouched
    return {**body, SEAL: seal}


def read_record(path: Path, strict: bool = False) -> tuple[dict, dict] | None:
    """The record at ``path`` and the files its seal vouches for ({rel: digest}), or None where
    there is no file.

    Raises:
        CorruptRecord: not UTF-8 JSON, not an object, a newer format, a content that does not
            match its seal, or (``strict``) no seal.
    """
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise CorruptRecord(path, "not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise CorruptRecord(
            path,
            f"not valid JSON, truncated or damaged: {e.msg} (line {e.lineno} column {e.colno})",
        ) from None
    if not isinstance(d, dict):
        raise CorruptRecord(path, f"a JSON {type(d).__name__}, not a record")
    seal = d.pop(SEAL, None)
    if seal is None:
        if strict:
            raise CorruptRecord(path, "no seal: not written by planecal")
        return d, {}
    if not isinstance(seal, dict) or not isinstance(seal.get("format"), int):
        raise CorruptRecord(path, "its seal is damaged")
    if seal["format"] > RECORD_FORMAT:
        raise CorruptRecord(
            path,
            f"record format {seal['format']}, written by a newer planecal; "
            f"this one reads format {RECORD_FORMAT}",
        )
    files = seal.get("files", {})
    if not isinstance(files, dict) or seal.get("sha256") != _content_sha256(d, files):
        raise CorruptRecord(path, "its content does not match its sha256: edited or damaged")
    return d, files


def check_files(record: Path, root: Path, files: dict) -> None:
    """Check that each file a record vouches for is there, with its size and sha256.

    Raises:
        CorruptRecord: naming the first file that is missing or differs.
    """
    for rel, want in files.items():
        p = root / rel
        if not p.is_file():
            raise CorruptRecord(p, f"missing; {record.name} vouches for it")
        size = p.stat().st_size
        if size != want.get("bytes"):
            raise CorruptRecord(p, f"{size} bytes, {want.get('bytes')} written")
        if file_digest(p)["sha256"] != want.get("sha256"):
            raise CorruptRecord(p, "its sha256 is not the one written")


__all__ = [
    "RECORD_FORMAT",
    "SEAL",
    "CorruptRecord",
    "CorruptWarning",
    "check_files",
    "read_record",
    "sealed",
]
