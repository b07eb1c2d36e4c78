"""Run weights outside git: the archive and restore commands, what ship and reevaluate say when
the weights are missing, and the repository that keeps no weights."""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest

from tether_gym.training import benchmark, weights
from tether_gym.training.evaluation import reevaluate

REPO = Path(__file__).resolve().parents[1]


def _make_results(root: Path) -> dict[str, bytes]:
    """A small results tree: two runs' text and weights."""
    files = {
        "benchmark/runs/A/config.yaml": b"train: {}\n",
        "benchmark/runs/A/model.json": b"{}\n",
        "benchmark/runs/A/model.zip": bytes(range(256)) * 40,
        "benchmark/runs/A/model.vecnormalize.pkl": b"\x80\x04stats",
        "benchmark/runs/A/checkpoints/model_10_steps.zip": b"ckpt" * 100,
        "benchmark/runs/A/checkpoints/model_10_steps.json": b"{}",
        "scouting/s1/B/best_model.zip": b"best" * 50,
        "benchmark/runs/A/logs/validation.csv": b"num_timesteps\n",
    }
    for rel, data in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    return files


WEIGHTS = {"benchmark/runs/A/model.zip", "benchmark/runs/A/model.vecnormalize.pkl",
           "benchmark/runs/A/checkpoints/model_10_steps.zip",
           "benchmark/runs/A/checkpoints/model_10_steps.json", "scouting/s1/B/best_model.zip"}


def test_weight_files_are_the_weights_only(tmp_path):
    _make_results(tmp_path)
    assert {p.as_posix() for p in weights.weight_files(tmp_path)} == WEIGHTS


def test_archive_and_restore_round_trip_and_resume(tmp_path):
    src, dst = tmp_path / "src", tmp_path / "dst"
    files = _make_results(src)
    out = weights.archive(tmp_path / "w.tar.gz", src)
    # the checksum file is sha256sum's format, of the archive's bytes
    digest, name = (tmp_path / "w.tar.gz.sha256").read_text().split()
    assert name == "w.tar.gz" and digest == hashlib.sha256(out.read_bytes()).hexdigest()
    with tarfile.open(out) as tar:
        names = tar.getnames()
        manifest = json.loads(tar.extractfile(weights.MANIFEST).read())
    assert names[0] == weights.MANIFEST and set(names[1:]) == WEIGHTS
    assert {e["path"] for e in manifest["files"]} == WEIGHTS

    report = weights.restore(out, dst)
    assert set(report.written) == WEIGHTS and not report.skipped
    for rel in WEIGHTS:
        assert (dst / rel).read_bytes() == files[rel]
    assert not (dst / "benchmark/runs/A/config.yaml").exists()  # text is git's, not the archive's
    # an interrupted restore resumes: one file gone, one altered, the rest in place
    (dst / "benchmark/runs/A/model.zip").unlink()
    (dst / "scouting/s1/B/best_model.zip").write_bytes(b"half")
    again = weights.restore(out, dst)
    assert set(again.written) == {"benchmark/runs/A/model.zip", "scouting/s1/B/best_model.zip"}
    assert len(again.skipped) == len(WEIGHTS) - 2
    assert (dst / "scouting/s1/B/best_model.zip").read_bytes() == files[
        "scouting/s1/B/best_model.zip"]
    assert not list(dst.rglob("*.tmp*"))  # no temporary file left behind


def _tar(path: Path, members: list[tuple[tarfile.TarInfo, bytes | None]]) -> Path:
    with tarfile.open(path, "w:gz") as tar:
        for info, data in members:
            tar.addfile(info, io.BytesIO(data) if data is not None else None)
    return path


def _member(name: str, data: bytes) -> tuple[tarfile.TarInfo, bytes]:
    info = tarfile.TarInfo(name)
    info.size = len(data)
    return info, data


def _manifest(entries: dict[str, bytes]) -> tuple[tarfile.TarInfo, bytes]:
    body = json.dumps({"format": 1, "files": [
        {"path": k, "size": len(v), "sha256": hashlib.sha256(v).hexdigest()}
        for k, v in entries.items()]}).encode()
    return _member(weights.MANIFEST, body)


@pytest.mark.parametrize("name", ["../evil.zip", "/abs/evil.zip", "a/../../evil.zip"])
def test_restore_refuses_path_traversal(tmp_path, name):
    arc = _tar(tmp_path / "bad.tar.gz", [_manifest({name: b"x"}), _member(name, b"x")])
    with pytest.raises(weights.WeightsError, match="outside the target directory"):
        weights.restore(arc, tmp_path / "dst")
    assert not (tmp_path / "evil.zip").exists() and not (tmp_path / "dst").exists()


def test_restore_refuses_links_unlisted_members_and_bad_checksums(tmp_path):
    link = tarfile.TarInfo("run/model.zip")
    link.type, link.linkname = tarfile.SYMTYPE, "/etc/passwd"
    arc = _tar(tmp_path / "link.tar.gz", [_manifest({"run/model.zip": b""}), (link, None)])
    with pytest.raises(weights.WeightsError, match="not a regular file"):
        weights.restore(arc, tmp_path / "d1")
    arc = _tar(tmp_path / "extra.tar.gz", [_manifest({}), _member("run/model.zip", b"x")])
    with pytest.raises(weights.WeightsError, match="not in its manifest"):
        weights.restore(arc, tmp_path / "d2")
    arc = _tar(tmp_path / "sum.tar.gz", [_manifest({"run/model.zip": b"good"}),
                                         _member("run/model.zip", b"evil")])
    with pytest.raises(weights.WeightsError, match="does not match the manifest"):
        weights.restore(arc, tmp_path / "d3")
    assert not (tmp_path / "d3" / "run" / "model.zip").exists()  # nothing half-written
    plain = _tar(tmp_path / "plain.tar.gz", [_member("run/model.zip", b"x")])
    with pytest.raises(weights.WeightsError, match="first member is not MANIFEST.json"):
        weights.restore(plain, tmp_path / "d4")


def test_restore_refuses_malformed_manifests_and_short_archives(tmp_path):
    for i, body in enumerate([b"[1, 2]", b"{not json", b'{"format": 1, "files": [{"path": 1}]}',
                              b'{"format": 2, "files": []}']):
        arc = _tar(tmp_path / f"m{i}.tar.gz", [_member(weights.MANIFEST, body)])
        with pytest.raises(weights.WeightsError, match="MANIFEST.json"):
            weights.restore(arc, tmp_path / f"d{i}")
    # a well-formed archive that lacks a file its manifest lists: truncated
    arc = _tar(tmp_path / "short.tar.gz", [_manifest({"a.zip": b"a", "b.zip": b"b"}),
                                           _member("a.zip", b"a")])
    with pytest.raises(weights.WeightsError, match="truncated: 1 file.*first: b.zip"):
        weights.restore(arc, tmp_path / "short")
    assert (tmp_path / "short" / "a.zip").read_bytes() == b"a"  # what arrived is kept


def test_a_write_error_is_not_called_a_bad_archive(tmp_path):
    src = tmp_path / "src"
    _make_results(src)
    out = weights.archive(tmp_path / "w.tar.gz", src)
    dst = tmp_path / "dst"
    (dst / "benchmark/runs/A/model.zip").mkdir(parents=True)  # a directory where a file goes
    with pytest.raises(OSError) as exc:
        weights.restore(out, dst)
    assert not isinstance(exc.value, weights.WeightsError)


def test_restore_refuses_truncated_and_altered_archives(tmp_path):
    src = tmp_path / "src"
    _make_results(src)
    out = weights.archive(tmp_path / "w.tar.gz", src)
    data = out.read_bytes()
    cut = tmp_path / "cut.tar.gz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(weights.WeightsError, match="truncated"):
        weights.restore(cut, tmp_path / "d1")
    # the same bytes with the archive's own checksum beside it: refused before reading
    shutil.copyfile(tmp_path / "w.tar.gz.sha256", tmp_path / "cut.tar.gz.sha256")
    with pytest.raises(weights.WeightsError, match="does not match"):
        weights.restore(cut, tmp_path / "d2")
    with pytest.raises(weights.WeightsError, match="no such archive"):
        weights.restore(tmp_path / "absent.tar.gz", tmp_path / "d3")


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout


@pytest.fixture
def history(tmp_path):
    """A repository that tracked run weights in one commit and removed them in the next."""
    if shutil.which("git") is None:
        pytest.skip("needs git")
    repo = tmp_path / "repo"
    (repo / "results").mkdir(parents=True)
    files = _make_results(repo / "results")
    _git(repo, "init", "-q")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "with weights")
    old = _git(repo, "rev-parse", "HEAD").strip()
    for rel in WEIGHTS:
        _git(repo, "rm", "-q", "--cached", f"results/{rel}")
        (repo / "results" / rel).unlink()
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "no weights")
    return repo, old, files


def test_restore_from_git_history(history):
    repo, old, files = history
    root = repo / "results"
    report = weights.restore_from_git(old, root, repo=repo)
    assert set(report.written) == WEIGHTS
    for rel in WEIGHTS:
        assert (root / rel).read_bytes() == files[rel]
    again = weights.restore_from_git(old, root, repo=repo)
    assert set(again.skipped) == WEIGHTS and not again.written
    with pytest.raises(weights.WeightsError, match="tracked no weight files"):
        weights.restore_from_git("HEAD", root, repo=repo)
    with pytest.raises(weights.WeightsError, match="'no-such-rev' is not a commit of this clone"):
        weights.restore_from_git("no-such-rev", root, repo=repo)
    # a relative root is the repository's, whatever the working directory
    (root / "benchmark/runs/A/model.zip").unlink()
    again = weights.restore_from_git(old, "results", repo=repo)
    assert again.written == ["benchmark/runs/A/model.zip"]


def test_restore_from_git_outside_a_repository(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("needs git")
    with pytest.raises(weights.WeightsError, match="git rev-parse --show-toplevel: .*not a git"):
        weights.restore_from_git("HEAD", tmp_path / "results", repo=tmp_path)


def _finished_run(tmp_path: Path) -> Path:
    """A finished run's text without its weights (as a clone of the repository has it)."""
    src = next((REPO / "results" / "benchmark" / "runs").glob("HaloRetrieval__ppo__0__*"))
    run = tmp_path / src.name
    (run / "logs").mkdir(parents=True)
    for rel in ("config.yaml", "model.json", "best_model.json", "evaluation.csv",
                "logs/validation.csv"):
        shutil.copyfile(src / rel, run / rel)
    return run


def test_ship_and_reevaluate_name_the_missing_weights(tmp_path, capsys):
    run = _finished_run(tmp_path)
    with pytest.raises(weights.WeightsError, match=r"missing .*model\.zip.*restore"):
        benchmark.ship(run, dest=tmp_path / "dest")
    assert not (tmp_path / "dest").exists() or not list((tmp_path / "dest").iterdir())
    with pytest.raises(weights.WeightsError, match=r"best_model\.zip"):
        reevaluate(run)
    assert benchmark.main(["ship", str(run), "--dest", str(tmp_path / "dest")]) == 2
    err = capsys.readouterr().err
    assert "model.zip" in err and "model.vecnormalize.pkl" in err and "restore" in err
    assert benchmark.main(["reevaluate", str(run)]) == 2


def test_the_commands_archive_and_restore(tmp_path, capsys):
    src = tmp_path / "src"
    _make_results(src)
    out = tmp_path / "w.tar.gz"
    assert benchmark.main(["archive", "--out", str(out), "--root", str(src)]) == 0
    assert benchmark.main(["restore", str(out), "--root", str(tmp_path / "dst")]) == 0
    assert "restored 5 file(s), 0 already in place" in capsys.readouterr().out
    assert benchmark.main(["restore", str(tmp_path / "nope.tar.gz")]) == 2
    assert "no such archive" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        benchmark.main(["restore"])  # neither an archive nor --git


# ------------------------------------------------------------------------------------------
# the repository itself
# ------------------------------------------------------------------------------------------
def _tracked() -> list[str]:
    if not (REPO / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "-C", str(REPO), "ls-files", "-z"], check=True,
                         capture_output=True).stdout.decode()
    return [p for p in out.split("\0") if p]


def test_git_ignores_run_weights_and_logs():
    paths = ["results/benchmark/runs/X/model.zip", "results/benchmark/runs/X/best_model.zip",
             "results/benchmark/runs/X/model.vecnormalize.pkl",
             "results/benchmark/runs/X/checkpoints/model_5_steps.json",
             "results/benchmark/runs/X/logs/progress.csv", "results/benchmark/X.log",
             "results/scouting/s1/episode.rrd", "figures/fig01.png"]
    keep = ["results/benchmark/runs/X/config.yaml", "results/benchmark/runs/X/model.json",
            "results/benchmark/runs/X/logs/validation.csv",
            "results/benchmark/runs/X/evaluation.csv", "agents/pretrained/halo_retrieval_ppo.zip",
            "agents/pretrained/halo_retrieval_ppo.vecnormalize.pkl"]
    _tracked()
    proc = subprocess.run(["git", "-C", str(REPO), "check-ignore", "--no-index", *paths, *keep],
                          capture_output=True, text=True)
    assert set(proc.stdout.split()) == set(paths)


def test_no_weights_tracked_outside_the_shipped_agents():
    """Outside ``agents/pretrained/`` no weight file is tracked."""
    stray = [p for p in _tracked() if not p.startswith("agents/pretrained/")
             and weights.is_weight_file(p)]
    assert stray == []


def test_the_tracked_tree_is_at_most_25_mb():
    size = sum((REPO / p).stat().st_size for p in _tracked() if (REPO / p).is_file())
    assert size <= 25e6, f"{size / 1e6:.1f} MB tracked"
    assert not [p for p in _tracked() if p.startswith("results/") and weights.is_weight_file(p)]
