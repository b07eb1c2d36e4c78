"""A run's weights live outside git: find them, say what is missing, archive and restore them.

The repository keeps the *text* of every training run (``config.yaml``, ``model.json``,
``logs/validation.csv``, ``evaluation.csv`` and ``evaluation.md``): the benchmark table and the
learning curves read nothing else.  A run's weights, the files this module calls
:data:`WEIGHT_PATTERNS` (``model.zip``, ``best_model.zip``, their VecNormalize ``.pkl`` files
and ``checkpoints/``), stay on the machine that trained the run and are ignored by git; so are
its console logs and SB3's ``progress.csv``.  Only the shipped agents
(``agents/pretrained/``) are committed.

Two ways bring the weights of runs you did not train back under ``results/``, both commands
of ``python -m tether_gym.training.benchmark``:

- an **archive**: ``archive --out weights.tar.gz`` packs every weight file under
  ``results/`` into a gzipped tarball whose first member, ``MANIFEST.json``, lists each
  file's path, size and SHA-256; ``weights.tar.gz.sha256`` beside it (``sha256sum``'s format)
  checks the download.  ``restore weights.tar.gz`` unpacks it;
- **git history**: ``restore --git REV`` writes the weight files that commit ``REV`` tracked
  under ``results/`` (runs whose weights were committed before the repository stopped
  storing them).

A restore writes each file atomically (a temporary file, checked against the archive's
checksum or, from git, written from git's object, then renamed), skips files already present
with the right content, and so resumes where an interrupted restore stopped.  It refuses
members outside the target directory (absolute paths, ``..``, links), members the manifest
does not list, malformed manifests, checksum mismatches and truncated archives, each with an
error naming the file.
"""

from __future__ import annotations

import fnmatch
import hashlib
import io
import json
import os
import subprocess
import tarfile
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from tether_gym.io import atomic_path, atomic_write_text

__all__ = ["MANIFEST", "WEIGHT_PATTERNS", "RestoreReport", "WeightsError", "archive",
           "is_weight_file", "missing_weights", "require_weights", "restore",
           "restore_from_git", "run_weight_names", "weight_files"]

#: the files of a run that are weights, as glob patterns on the path relative to the results
#: directory (``*`` crosses directories)
WEIGHT_PATTERNS = ("*.zip", "*.pkl", "*/checkpoints/*")
#: the archive's first member: {"format": 1, "files": [{"path", "size", "sha256"}, ...]}
MANIFEST = "MANIFEST.json"
DEFAULT_ROOT = Path("results")
_CHUNK = 1 << 20


class WeightsError(ValueError):
    """A run's weights are missing, or an archive cannot be restored (the message says why)."""


def is_weight_file(relpath: str | os.PathLike) -> bool:
    """Whether the path (relative to the results directory) is a weight file."""
    p = PurePosixPath(Path(relpath).as_posix())
    return any(fnmatch.fnmatch(str(p), pat) for pat in WEIGHT_PATTERNS)


def weight_files(root: str | os.PathLike = DEFAULT_ROOT) -> list[Path]:
    """Every weight file under ``root``, as paths relative to it, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise WeightsError(f"{root}: not a directory (the results directory to archive)")
    found = []
    for path in root.rglob("*"):
        if path.is_file() and not path.is_symlink() and not path.name.startswith("."):
            rel = path.relative_to(root)
            if is_weight_file(rel):
                found.append(rel)
    return sorted(found, key=lambda p: p.as_posix())


def _how_to_get(run_dir: Path) -> str:
    return ("git keeps no run weights: "
            "train the run here, or restore its weights with `python -m "
            "tether_gym.training.benchmark restore ARCHIVE` (an archive made by its "
            "`archive` command) or `... restore --git REV` (a commit that still tracked them)")


def run_weight_names(run_dir: str | os.PathLike, stem: str = "model") -> list[str]:
    """The weight files a run's model ``stem`` (``model`` or ``best_model``) needs: its zip
    and the VecNormalize statistics its sidecar names."""
    names = [f"{stem}.zip"]
    meta = Path(run_dir) / f"{stem}.json"
    if stem != "model" and not meta.is_file():
        meta = Path(run_dir) / "model.json"
    if meta.is_file():
        entry = json.loads(meta.read_text()).get("vecnormalize")
        if entry:
            names.append(entry if stem == "model" else f"{stem}.vecnormalize.pkl")
    return names


def missing_weights(run_dir: str | os.PathLike, names: Iterable[str]) -> list[Path]:
    """The files among ``names`` (relative to ``run_dir``) that are not there."""
    run_dir = Path(run_dir)
    return [run_dir / n for n in names if not (run_dir / n).is_file()]


def require_weights(run_dir: str | os.PathLike, names: Iterable[str]) -> None:
    """Raise :class:`WeightsError` naming every missing file among ``names`` and how to get
    them back."""
    run_dir = Path(run_dir)
    missing = missing_weights(run_dir, names)
    if missing:
        listed = ", ".join(str(m) for m in missing)
        raise WeightsError(f"{run_dir}: missing {listed}; {_how_to_get(run_dir)}")


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


# ------------------------------------------------------------------------------------------
# archive
# ------------------------------------------------------------------------------------------
def archive(out: str | os.PathLike, root: str | os.PathLike = DEFAULT_ROOT) -> Path:
    """Pack every weight file under ``root`` into the gzipped tarball ``out`` (its members
    named relative to ``root``, :data:`MANIFEST` first) and write ``<out>.sha256`` beside it.
    Both are written atomically; returns ``out``."""
    root, out = Path(root), Path(out)
    files = weight_files(root)
    if not files:
        raise WeightsError(f"{root}: no weight files to archive (patterns: "
                           f"{', '.join(WEIGHT_PATTERNS)})")
    entries = [{"path": rel.as_posix(), "size": (root / rel).stat().st_size,
                "sha256": _sha256_file(root / rel)} for rel in files]
    manifest = json.dumps({"format": 1, "files": entries}, indent=1).encode()
    with atomic_path(out) as tmp:
        with tarfile.open(tmp, "w:gz") as tar:
            info = tarfile.TarInfo(MANIFEST)
            info.size, info.mode = len(manifest), 0o644
            tar.addfile(info, io.BytesIO(manifest))
            for entry in entries:
                info = tarfile.TarInfo(entry["path"])
                info.size, info.mode = entry["size"], 0o644
                with open(root / entry["path"], "rb") as f:
                    tar.addfile(info, f)
    atomic_write_text(Path(f"{out}.sha256"), f"{_sha256_file(out)}  {out.name}\n")
    return out


# ------------------------------------------------------------------------------------------
# restore
# ------------------------------------------------------------------------------------------
@dataclass
class RestoreReport:
    """What a restore did, by path relative to the target directory."""

    written: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # already there, with the right content

    def __str__(self) -> str:
        return (f"restored {len(self.written)} file(s), {len(self.skipped)} already in place")


def _safe_target(root: Path, name: str, source: str) -> Path:
    """``root / name``, refused if ``name`` is absolute or leaves ``root``."""
    p = PurePosixPath(name)
    if p.is_absolute() or ".." in p.parts or not p.parts or name.startswith("/"):
        raise WeightsError(f"{source}: member {name!r} is outside the target directory "
                           f"(absolute or with '..'): refused")
    return root.joinpath(*p.parts)


def _check_archive_checksum(path: Path) -> None:
    side = Path(f"{path}.sha256")
    if not side.is_file():
        return
    try:
        expected = side.read_text().split()[0].lower()
    except IndexError:
        raise WeightsError(f"{side}: empty (expected '<sha256>  {path.name}')") from None
    actual = _sha256_file(path)
    if actual != expected:
        raise WeightsError(f"{path}: SHA-256 {actual} does not match {side} ({expected}): "
                           f"the download is incomplete or altered")


def _unreadable(path: Path, exc: BaseException) -> WeightsError:
    return WeightsError(f"{path}: unreadable or truncated archive ({exc}); download it again "
                        f"(what was restored so far is kept, and checked again on the next "
                        f"restore)")


def _read_manifest(path: Path, raw: bytes) -> dict[str, dict]:
    """The manifest's entries by path, each checked: a str path, an int size >= 0 and a
    64-digit hex SHA-256."""
    try:
        manifest = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise WeightsError(f"{path}: {MANIFEST} is not JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != 1 \
            or not isinstance(manifest.get("files"), list):
        raise WeightsError(f"{path}: {MANIFEST} is not a format-1 manifest (expected "
                           f'{{"format": 1, "files": [...]}})')
    out = {}
    for i, e in enumerate(manifest["files"]):
        ok = (isinstance(e, dict) and isinstance(e.get("path"), str)
              and isinstance(e.get("size"), int) and e["size"] >= 0
              and isinstance(e.get("sha256"), str) and len(e["sha256"]) == 64
              and all(c in "0123456789abcdef" for c in e["sha256"]))
        if not ok:
            raise WeightsError(f"{path}: {MANIFEST} files[{i}] = {e!r}: expected a path, a "
                               f"size >= 0 and a 64-digit hex sha256")
        out[e["path"]] = e
    return out


def restore(path: str | os.PathLike, root: str | os.PathLike = DEFAULT_ROOT) -> RestoreReport:
    """Unpack the weights archive ``path`` (made by :func:`archive`) into ``root``.

    The archive's own checksum is checked first when ``<path>.sha256`` is beside it; then
    every member against the manifest.  Files already in place with the manifest's checksum
    are skipped, so a restore cut short resumes."""
    path, root = Path(path), Path(root)
    if not path.is_file():
        raise WeightsError(f"{path}: no such archive")
    _check_archive_checksum(path)
    report = RestoreReport()
    seen: set[str] = set()
    try:
        tar = tarfile.open(path, "r:gz")
    except (tarfile.ReadError, EOFError, OSError, zlib.error) as exc:
        raise _unreadable(path, exc) from exc
    with tar:
        try:
            first = tar.next()
            if first is None or first.name != MANIFEST or not first.isfile():
                raise WeightsError(f"{path}: its first member is not {MANIFEST} (not an "
                                   f"archive made by the benchmark's archive command)")
            expected = _read_manifest(path, tar.extractfile(first).read())
            members = iter(tar)
        except (tarfile.ReadError, EOFError, OSError, zlib.error) as exc:
            raise _unreadable(path, exc) from exc
        for e in expected:
            _safe_target(root, e, str(path))
        while True:
            try:
                member = next(members, None)
            except (tarfile.ReadError, EOFError, OSError, zlib.error) as exc:
                raise _unreadable(path, exc) from exc
            if member is None:
                break
            if member.offset == first.offset:  # the manifest, read above
                continue
            if member.name not in expected:
                raise WeightsError(f"{path}: member {member.name!r} is not in its "
                                   f"manifest: refused")
            if not member.isfile():
                raise WeightsError(f"{path}: member {member.name!r} is not a regular "
                                   f"file (links and devices are refused)")
            entry = expected[member.name]
            target = _safe_target(root, member.name, str(path))
            seen.add(member.name)
            if target.is_file() and target.stat().st_size == entry["size"] \
                    and _sha256_file(target) == entry["sha256"]:
                report.skipped.append(member.name)
                continue
            src = tar.extractfile(member)
            h = hashlib.sha256()
            with atomic_path(target) as tmp:  # a write error is reported as it is
                with open(tmp, "wb") as f:
                    while True:
                        try:
                            chunk = src.read(_CHUNK)
                        except (tarfile.ReadError, EOFError, OSError, zlib.error) as exc:
                            raise _unreadable(path, exc) from exc
                        if not chunk:
                            break
                        h.update(chunk)
                        f.write(chunk)
                if h.hexdigest() != entry["sha256"]:
                    raise WeightsError(f"{path}: {member.name}: SHA-256 {h.hexdigest()} "
                                       f"does not match the manifest's {entry['sha256']}")
            report.written.append(member.name)
    missing = sorted(set(expected) - seen)
    if missing:
        raise WeightsError(f"{path}: truncated: {len(missing)} file(s) of its manifest are "
                           f"not in it (first: {missing[0]})")
    return report


def _git(args: Sequence[str], repo: Path, **kw) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, check=True,
                              **kw)
    except FileNotFoundError:
        raise WeightsError("restore --git needs the git command") from None
    except subprocess.CalledProcessError as exc:
        err = exc.stderr or b""
        msg = (err.decode(errors="replace") if isinstance(err, bytes) else err).strip()
        raise WeightsError(f"git {' '.join(args)}: {msg or exc}") from None


def _git_blob_id(path: Path) -> str:
    h = hashlib.sha1()  # git's object id of the file's content, to skip what is in place
    h.update(f"blob {path.stat().st_size}\0".encode())
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def restore_from_git(rev: str, root: str | os.PathLike = DEFAULT_ROOT,
                     repo: str | os.PathLike = ".") -> RestoreReport:
    """Write the weight files that commit ``rev`` of the repository ``repo`` tracked under
    ``root`` (a directory inside ``repo``; relative to ``repo`` if relative) into ``root``:
    atomically, skipping files already in place with that content (git's SHA-1 object id)."""
    repo = Path(repo)
    root = Path(root)
    if not root.is_absolute():
        root = repo / root
    top = Path(_git(["rev-parse", "--show-toplevel"], repo, text=True).stdout.strip())
    try:
        prefix = (root.resolve().relative_to(top.resolve())).as_posix()
    except ValueError:
        raise WeightsError(f"{root}: not inside the repository {top}") from None
    try:
        _git(["rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"], repo)
    except WeightsError:
        raise WeightsError(f"git: {rev!r} is not a commit of this clone (a shallow clone "
                           f"lacks the history: git fetch --unshallow)") from None
    listing = _git(["ls-tree", "-r", "-z", rev, "--", prefix], top).stdout.split(b"\0")
    report = RestoreReport()
    for line in filter(None, listing):
        meta, name = line.split(b"\t", 1)
        mode, kind, blob = meta.decode().split()
        rel = PurePosixPath(name.decode()).relative_to(prefix) if prefix != "." \
            else PurePosixPath(name.decode())
        if kind != "blob" or mode == "120000" or not is_weight_file(rel):
            continue
        target = _safe_target(root, rel.as_posix(), f"git {rev}")
        if target.is_file() and _git_blob_id(target) == blob:
            report.skipped.append(rel.as_posix())
            continue
        data = _git(["cat-file", "blob", blob], top).stdout
        with atomic_path(target) as tmp:
            tmp.write_bytes(data)
        report.written.append(rel.as_posix())
    if not report.written and not report.skipped:
        raise WeightsError(f"git {rev}: tracked no weight files under {prefix}/")
    return report
