"""Sweep stores that cannot rot: each chunk's checksum recorded with its done flag, a resume that
recomputes the chunks whose stored files are missing, truncated or altered (and then equals an
uncorrupted store bit for bit), ``wmrdyn sweep --verify``, stores that cannot be repaired refused, and
the sizes of a sweep checked before anything runs. The runs are small and on the NumPy twin."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
xr = pytest.importorskip("xarray")
zarr = pytest.importorskip("zarr")

import wmrdyn.io.sweep as sweep_module  # noqa: E402
from wmrdyn.io._design import MAX_CHUNK_BYTES, MAX_CHUNKS, MAX_SAMPLES, MIN_CHUNK, SMALL_CHUNKS  # noqa: E402
from wmrdyn.io.cli import main  # noqa: E402
from wmrdyn.io.scenario import template, tomllib  # noqa: E402
from wmrdyn.io.sweep import SweepError, parse_sweep, sweep, verify_store  # noqa: E402

BASE = tomllib.loads(template("rigid-body"))
BASE["simulation"].update(duration=0.05, dt=1e-3)
# 16 samples in 4 chunks, the last of 1 sample (its Zarr chunk written in part: read back by Zarr on a write)
TABLE = {"robot.mass": [8.0, 9.0, 10.0, 11.0], "initial.velocity[0]": [0.0, 0.5, 1.0, 1.5], "chunk_size": 5}


def file(table=TABLE, base=BASE, **simulation):
    data = copy.deepcopy(base)
    data["simulation"].update(simulation)
    data["sweep"] = copy.deepcopy(table)
    return data


@pytest.fixture(autouse=True)
def numpy_twin(monkeypatch):
    """Every chunk on the NumPy twin: nothing to compile (the backend is passed to the workers)."""
    monkeypatch.setattr(sweep_module, "_backend", lambda: "numpy")


@pytest.fixture(scope="module")
def client():
    import logging

    import distributed

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                                       silence_logs=logging.CRITICAL)  # fmt: skip
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def files(store: Path) -> dict:
    """relative path -> bytes of every file of a store."""
    return {str(p.relative_to(store)): p.read_bytes() for p in sorted(store.rglob("*")) if p.is_file()}


def chunk_file(store: Path, name: str, k: int) -> Path:
    """The file of chunk ``k`` of the array ``name``, found from the store's own layout (Zarr format 2:
    NAME/k.0 for a 2-D array, NAME/c/k/0 under format 3)."""
    import json

    meta = store / name / ".zarray"
    if meta.is_file():
        ndim = len(json.loads(meta.read_text())["shape"])
        sep = json.loads(meta.read_text()).get("dimension_separator") or "."
        path = store / name / sep.join([str(k)] + ["0"] * (ndim - 1))
    else:  # pragma: no cover - a format-3 store
        ndim = len(json.loads((store / name / "zarr.json").read_text())["shape"])
        path = store / name / "c" / str(k) / "/".join(["0"] * (ndim - 1))
    assert path.is_file(), sorted(p.name for p in (store / name).iterdir())
    return path


def corrupt(store: Path) -> None:
    """The issue's reproduction: one chunk file deleted, a byte flipped in another, a third truncated."""
    chunk_file(store, "final_pose", 1).unlink()
    flipped = chunk_file(store, "final_velocity", 2)
    data = bytearray(flipped.read_bytes())
    data[len(data) // 2] ^= 0x01
    flipped.write_bytes(bytes(data))
    truncated = chunk_file(store, "final_kinetic_energy", 3)
    truncated.write_bytes(truncated.read_bytes()[:10])


@pytest.fixture(scope="module")
def pristine(client, tmp_path_factory):
    """An uncorrupted store of the design, made once."""
    store = tmp_path_factory.mktemp("pristine") / "r.zarr"
    import wmrdyn.io.sweep as module

    old = module._backend
    module._backend = lambda: "numpy"
    try:
        sweep(file(), store, client=client)
    finally:
        module._backend = old
    return store


# -- checksums and repair -----------------------------------------------------------------------------


def test_each_chunk_records_the_checksum_of_its_stored_files(pristine):
    from wmrdyn.io._store import _metadata, _results_in, chunk_digest

    group = zarr.open_group(str(pristine), mode="r")
    sums = np.asarray(group["checksum"][:])
    assert group["done"][:].tolist() == [1, 1, 1, 1] and len(set(sums.tolist())) == 4 and np.all(sums != 0)
    metas = {name: _metadata(pristine, name) for name in _results_in(pristine)}
    assert sorted(metas) == ["final_kinetic_energy", "final_pose", "final_velocity", "path_length"]
    assert [chunk_digest(pristine, k, metas)[0] for k in range(4)] == sums.tolist()
    state = verify_store(pristine, file())
    assert state.done.tolist() == [True] * 4 and state.damaged == {} and state.checked
    assert state.bytes_read == sum(chunk_file(pristine, n, k).stat().st_size for n in metas for k in range(4))


def test_a_damaged_store_is_found_recomputed_and_then_equals_an_uncorrupted_one(client, pristine, tmp_path):
    store = tmp_path / "r.zarr"
    sweep(file(), store, client=client)
    assert files(store) == files(pristine)  # the same design writes the same bits
    corrupt(store)
    with pytest.raises(Exception, match="(?i)blosc|decompress|codec|buffer|size"):  # what a reader met before
        xr.open_zarr(store).final_kinetic_energy.values
    state = verify_store(store)
    assert sorted(state.damaged) == [1, 2, 3] and state.done.tolist() == [True, False, False, False]
    assert state.damaged[1] == "final_pose/1.0 missing"
    assert "checksum differs" in state.damaged[2] and "checksum differs" in state.damaged[3]
    ran = []
    run = sweep(file(), store, client=client, on_chunk=ran.append)
    assert run.repaired == (1, 2, 3) and run.skipped == 1 and sorted(ran) == [1, 2, 3]
    assert set(run.damage) == {1, 2, 3} and "missing" in run.damage[1]
    assert files(store) == files(pristine)  # bit for bit, every file
    ds = xr.open_zarr(store)
    assert np.all(np.isfinite(ds.final_pose.values)) and np.all(np.isfinite(ds.final_kinetic_energy.values))
    assert sweep(file(), store, client=client).repaired == ()


def test_damaged_flags_and_checksums_are_recomputed(client, pristine, tmp_path):
    store = tmp_path / "r.zarr"
    sweep(file(), store, client=client)
    chunk_file(store, "done", 0).write_bytes(b"\x02\x01")  # a flag that cannot be decoded
    chunk_file(store, "checksum", 2).unlink()  # a chunk marked done without its checksum
    state = verify_store(store)
    assert sorted(state.damaged) == [0, 2] and state.damaged[0] == "its done flag is unreadable", state.damaged
    assert "checksum differs" in state.damaged[2]
    run = sweep(file(), store, client=client)
    assert run.repaired == (0, 2) and files(store) == files(pristine)


def test_a_chunk_not_done_is_run_not_reported(client, pristine, tmp_path):
    store = tmp_path / "r.zarr"
    sweep(file(), store, client=client)
    zarr.open_group(str(store), mode="r+")["done"][3] = 0  # as an interrupted sweep leaves it
    chunk_file(store, "final_pose", 3).write_bytes(b"half")  # its files half-written
    state = verify_store(store)
    assert state.damaged == {} and state.done.tolist() == [True, True, True, False]
    run = sweep(file(), store, client=client)
    assert run.repaired == () and run.skipped == 3 and files(store) == files(pristine)


@pytest.mark.parametrize("damage, message", [
    (lambda s: (s / ".zattrs").write_text("{"), "its metadata file .zattrs is missing, unreadable or altered"),
    (lambda s: (s / "final_pose" / ".zarray").unlink(), "its metadata file final_pose/.zarray is missing"),
    (lambda s: (s / ".zmetadata").unlink(), "its consolidated metadata (.zmetadata) is missing"),
    (lambda s: (s / "robot.mass" / "0").write_bytes(b"0123456789"), "its coordinate file robot.mass/0 is altered"),
])  # fmt: skip
def test_a_store_that_cannot_be_repaired_is_refused_and_kept_as_it_is(client, pristine, tmp_path, damage, message):
    store = tmp_path / "r.zarr"
    sweep(file(), store, client=client)
    damage(store)
    before = files(store)
    with pytest.raises(SweepError) as info:
        verify_store(store)
    assert message in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(SweepError, match=re.escape(message)):
        sweep(file(), store, client=client)
    assert files(store) == before and not (tmp_path / "r.zarr.lock").exists()


# -- the command line ---------------------------------------------------------------------------------


def _toml(path: Path, table=TABLE) -> Path:
    lines = [f'"{k}" = {v}' if "." in k else f"{k} = {v}" for k, v in table.items()]
    text = template("rigid-body").replace("duration = 10.0", "duration = 0.05")
    path.write_text(text + "\n[sweep]\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_cli_verify_then_the_same_command_repairs(tmp_path, capsys):
    sweep_file = _toml(tmp_path / "s.toml")
    store = tmp_path / "r.zarr"
    assert main(["sweep", str(sweep_file), "--out", str(store), "--workers", "1", "-q"]) == 0
    capsys.readouterr()
    assert main(["sweep", "--verify", str(store)]) == 0
    out = capsys.readouterr().out
    assert "4 of 4 done, their files equal their checksums" in out and out.rstrip().endswith("sound"), out
    assert main(["sweep", str(sweep_file), "--verify", str(store)]) == 0  # the store is this file's
    capsys.readouterr()
    sound = files(store)
    corrupt(store)
    assert main(["sweep", "--verify", str(store)]) == 1
    captured = capsys.readouterr()
    err = captured.err
    assert captured.out == "" and err.count("\n") == 1 and err.startswith(f"wmrdyn sweep: failed: --verify {store}: 3 of the chunks"), err
    assert "chunk 1: final_pose/1.0 missing" in err and "chunk 2:" in err and "chunk 3:" in err
    assert f"running the sweep again (wmrdyn sweep {sweep_file} --out {store}) recomputes them" in err
    assert main(["sweep", str(sweep_file), "--out", str(store), "--workers", "1", "-q"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith(f"wmrdyn sweep: repaired: recomputed chunks 1, 2, 3 of {store}")
    assert files(store) == sound  # bit for bit, every file
    assert main(["sweep", "--verify", str(store)]) == 0


def test_cli_verify_refusals_are_one_line(tmp_path, capsys, client, pristine):
    store = tmp_path / "r.zarr"
    sweep(file(), store, client=client)
    (store / "final_velocity" / ".zarray").write_text("{}")
    assert main(["sweep", "--verify", str(store)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "its metadata file final_velocity/.zarray is missing, unreadable or altered" in err
    assert "remove the store and run the sweep again" in err
    assert main(["sweep", "--verify", str(tmp_path / "absent.zarr")]) == 2
    assert "no such store" in capsys.readouterr().err
    (tmp_path / "plain").mkdir()
    assert main(["sweep", "--verify", str(tmp_path / "plain")]) == 2
    assert "--verify" in (err := capsys.readouterr().err) and "is not a wmrdyn sweep store" in err
    assert main(["sweep", "--verify", str(pristine), "--workers", "2"]) == 2
    assert "--workers: --verify checks a store and runs nothing" in capsys.readouterr().err
    other = _toml(tmp_path / "o.toml", dict(TABLE, **{"robot.mass": [8.0, 9.0, 10.0, 12.0]}))
    assert main(["sweep", str(other), "--verify", str(pristine)]) == 2
    assert "holds the results of another sweep" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["sweep", str(other)])
    assert info.value.code == 2 and "required: --out" in capsys.readouterr().err


# -- sizes, before anything runs ----------------------------------------------------------------------


def _refused(table, **simulation) -> str:
    with pytest.raises(SweepError) as info:
        parse_sweep(file(table, **simulation))
    return str(info.value)


def _fits(message: str) -> int:
    return int(re.search(r"(\w+) = (\d+) fits", message).group(2))


def test_samples_beyond_the_limit_are_refused_with_a_value_that_fits():
    text = _refused({"design": "random", "samples": 16777216, "robot.mass": {"uniform": [8.0, 9.0]}})
    assert text.startswith("[sweep] samples: at most 2097152") and _fits(text) == MAX_SAMPLES, text
    text = _refused({"robot.mass": {"linspace": [8, 9, 2048]}, "robot.inertia": {"linspace": [0.5, 1, 2048]}})
    assert f"= 4194304 samples, more than {MAX_SAMPLES}" in text


def test_a_chunk_too_large_for_a_worker_is_refused_and_the_value_offered_fits():
    # 2001 saved samples per robot (save_every = 1 over 2000 steps): 256 kB a robot, 2096 robots per 512 MiB
    table = {"design": "random", "samples": 3000, "robot.mass": {"uniform": [8.0, 9.0]}, "save_every": 1, "chunk_size": 3000}
    text = _refused(table, duration=2.0)
    assert (
        text.startswith("[sweep] chunk_size: a chunk of 3000 robots holds about 733 MiB") and f"{MAX_CHUNK_BYTES // 2**20} MiB" in text
    ), text
    assert parse_sweep(file(dict(table, chunk_size=_fits(text)), duration=2.0)).chunk_size == _fits(text) == 2048
    # beyond the sweep's samples: one chunk of the samples there are, its Zarr chunk no larger
    d = parse_sweep(file(dict(TABLE, chunk_size=16777216)))
    assert d.n_chunks == 1 and d.chunk_size == 16777216


def test_a_huge_chunk_size_writes_chunks_of_the_samples_there_are(client, tmp_path):
    store = tmp_path / "h.zarr"
    sweep(file(dict(TABLE, chunk_size=16777216)), store, client=client)
    group = zarr.open_group(str(store), mode="r")
    assert group["final_pose"].chunks == (16, 3) and group["done"][:].tolist() == [1]
    assert sum(p.stat().st_size for p in store.rglob("*") if p.is_file()) < 100_000


def test_too_many_or_too_small_chunks_are_refused_and_the_value_offered_fits():
    table = {"design": "random", "samples": 300, "robot.mass": {"uniform": [8.0, 9.0]}, "chunk_size": 1}
    text = _refused(table)
    assert text.startswith(
        f"[sweep] chunk_size: 1 cuts the 300 samples into 300 chunks of fewer robots than a block of the kernels ({MIN_CHUNK})"
    )
    assert f"the limit of {SMALL_CHUNKS} such chunks" in text and _fits(text) == MIN_CHUNK
    assert parse_sweep(file(dict(table, chunk_size=_fits(text)))).n_chunks == 10
    assert parse_sweep(file(dict(table, samples=12, chunk_size=1))).n_chunks == 12  # a few small chunks are fine
    big = dict(table, samples=200_000, chunk_size=32)
    text = _refused(big)
    assert text.startswith(f"[sweep] chunk_size: 32 cuts the 200000 samples into 6250 chunks, more than the limit of {MAX_CHUNKS}"), text
    assert _fits(text) == 64 and parse_sweep(file(dict(big, chunk_size=64))).n_chunks == 3125
    del big["chunk_size"]
    default = parse_sweep(file(dict(big, save_every=1), duration=0.5))  # 501 samples kept, 64 kB a robot
    assert default.chunk_size == 1024 and default.n_chunks == 196


def test_a_robot_that_keeps_more_than_a_chunk_may_hold_is_refused():
    text = _refused({"robot.mass": [8.0], "save_every": 1}, duration=5000.0, dt=1e-3)
    assert text.startswith("[sweep] save_every: one robot keeps 5000001 samples") and "keep fewer samples per robot" in text, text


def test_the_default_chunk_grows_to_stay_within_the_chunk_limit():
    from wmrdyn.io._design import _chunk_size

    assert _chunk_size({}, 2**21, 501, 1) == 1024  # about 64 MiB of samples: 2048 chunks
    # 5001 samples kept (640 kB a robot): 96 robots would make 21846 chunks; 512 make 4096, within 512 MiB
    assert _chunk_size({}, 2**21, 5001, 1) == 512 and -(-(2**21) // 512) == MAX_CHUNKS
    assert _chunk_size({}, 12, 101, 0) == 2048  # a chunk larger than the sweep: its store's chunks are the samples'
