"""Crafted files are refused with a PhriError naming the file and the entry or field: `.npz` logs
(through `phri.io.load` and `phri plot`), limits JSON and TOML scenarios; `phri plot --out`
never touches a user's file."""

from __future__ import annotations

import io as _io
import json
import resource
import zipfile
from pathlib import Path

import numpy as np
import phri
import pytest
from phri import io, sim
from phri.cli import main
from phri.safety import load_limits

# ------------------------------------------------------------------------------------ logs


def small_log(ticks: int = 200, **meta) -> sim.Log:
    rng = np.random.default_rng(1)
    signals = {
        "time": np.arange(ticks) * 1e-3,
        "q_true": rng.normal(size=(ticks, 2)),
        "detected": rng.random(ticks) > 0.9,
    }
    return sim.Log(signals, {"dt": 1e-3, "n": 2, **meta})


def arrays_of(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def with_meta(tmp_path: Path, name: str, edit) -> Path:
    """A copy of a valid log whose metadata dict is changed by `edit`."""
    src = small_log().save(tmp_path / "src.npz")
    arrays = arrays_of(src)
    meta = json.loads(str(arrays["__meta__"]))
    edit(meta)
    arrays["__meta__"] = np.array(json.dumps(meta))
    out = tmp_path / name
    np.savez(out, **arrays)
    return out


def npy_bytes(header: dict, body: bytes = b"") -> bytes:
    """An npy v1 member with a hand-written header (its shape need not match the body)."""
    text = repr(header).encode("latin1")
    pad = 64 - (10 + len(text) + 1) % 64
    text += b" " * pad + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text + body


def refuses(path: Path, *words: str) -> str:
    with pytest.raises(phri.PhriError) as info:
        io.load(path)
    assert type(info.value) is phri.PhriError
    message = str(info.value)
    assert path.name in message
    for w in words:
        assert w in message, message
    return message


def test_bit_flips_in_compressed_data_name_the_file(tmp_path):
    good = small_log(5000).save(tmp_path / "good.npz", compress=True)
    data = bytearray(good.read_bytes())
    failures = 0
    for k, offset in enumerate(range(200, len(data) - 200, max(1, len(data) // 40))):
        bad = tmp_path / f"flip{k}.npz"
        flipped = bytearray(data)
        flipped[offset] ^= 0x10
        bad.write_bytes(bytes(flipped))
        try:
            back = io.load(bad)
        except phri.PhriError as exc:
            assert bad.name in str(exc)
            failures += 1
        else:  # a flip in a zip field nobody reads: the data must still be exactly right
            assert back == io.load(good)
    assert failures > 30


# The first file has a duplicate member on purpose (zipfile warns when writing it).
@pytest.mark.filterwarnings("ignore:Duplicate name:UserWarning")
def test_npy_header_of_a_huge_shape_is_refused_before_reading(tmp_path):
    arrays = arrays_of(small_log().save(tmp_path / "src.npz"))
    bad = tmp_path / "huge_header.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        for k, v in arrays.items():
            buf = _io.BytesIO()
            np.save(buf, v)
            zf.writestr(f"{k}.npy", buf.getvalue())
        header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
        zf.writestr("q_true.npy", npy_bytes(header, b"\0" * 64))
    # the duplicate member name is itself refused, or its size mismatch
    refuses(bad)
    bad2 = tmp_path / "huge_header2.npz"
    with zipfile.ZipFile(bad2, "w") as zf:
        for k, v in arrays.items():
            if k == "q_true":
                header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
                zf.writestr("q_true.npy", npy_bytes(header, b"\0" * 64))
                continue
            buf = _io.BytesIO()
            np.save(buf, v)
            zf.writestr(f"{k}.npy", buf.getvalue())
    refuses(bad2, "q_true")


def test_deflate_bomb_is_refused_from_the_directory_without_inflating(tmp_path):
    arrays = arrays_of(small_log().save(tmp_path / "src.npz"))
    bad = tmp_path / "bomb.npz"
    big = 3 << 30  # 3 GiB of zeros claimed by the header, 3 MB compressed in a real bomb
    with zipfile.ZipFile(bad, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for k, v in arrays.items():
            buf = _io.BytesIO()
            np.save(buf, v)
            zf.writestr(f"{k}.npy", buf.getvalue())
        header = {"descr": "<f8", "fortran_order": False, "shape": (big // 8,)}
        # a member whose directory size disagrees with its header: only the head is written
        zf.writestr("bomb.npy", npy_bytes(header, b"\0" * (1 << 20)))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    refuses(bad, "bomb")
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert after - before < 200_000  # kB: nothing near the 3 GiB the header claims


def test_a_log_bigger_than_the_cap_is_refused_by_size(tmp_path):
    arrays = arrays_of(small_log().save(tmp_path / "src.npz"))
    meta = json.loads(str(arrays["__meta__"]))
    ticks = (io.MAX_LOG_BYTES // 16) + 1
    meta.update(ticks=ticks, signals=["time", "q_true"])
    bad = tmp_path / "toobig.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        for name, shape in (("time", (ticks,)), ("q_true", (ticks, 2))):
            header = {"descr": "<f8", "fortran_order": False, "shape": shape}
            zf.writestr(f"{name}.npy", npy_bytes(header))
        buf = _io.BytesIO()
        np.save(buf, np.array(json.dumps(meta)))
        zf.writestr("__meta__.npy", buf.getvalue())
    refuses(bad)


def test_deeply_nested_metadata_is_refused(tmp_path):
    arrays = arrays_of(small_log().save(tmp_path / "src.npz"))
    text = str(arrays["__meta__"])
    arrays["__meta__"] = np.array(text[:-1] + ', "note": ' + "[" * 100_000 + "]" * 100_000 + "}")
    bad = tmp_path / "deep.npz"
    np.savez(bad, **arrays)
    refuses(bad, "__meta__")


def test_a_member_that_is_not_npy_names_the_entry(tmp_path):
    src = small_log().save(tmp_path / "src.npz")
    bad = tmp_path / "textmember.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "q_true.npy":
                data = b"just some text, not an npy array"
            zout.writestr(item.filename, data)
    refuses(bad, "q_true")


@pytest.mark.parametrize(
    ("name", "edit", "field"),
    [
        ("dt0", lambda m: m.update(dt=0), "'dt'"),
        ("dtneg", lambda m: m.update(dt=-1e-3), "'dt'"),
        ("dtstr", lambda m: m.update(dt="1ms"), "'dt'"),
        ("ntwo", lambda m: m.update(n="two"), "'n'"),
        ("nzero", lambda m: m.update(n=0), "'n'"),
        ("nneg", lambda m: m.update(n=-3), "'n'"),
        ("nmillion", lambda m: m.update(n=10**6), "'n'"),
        ("nbool", lambda m: m.update(n=True), "'n'"),
        ("ticks", lambda m: m.update(ticks="x"), "'ticks'"),
        ("signals", lambda m: m.update(signals={"a": 1}), "'signals'"),
        ("scenario", lambda m: m.update(scenario=[1]), "'scenario'"),
        ("experiment", lambda m: m.update(phri_experiment={"experiment": 1}), "phri_experiment"),
        ("experiment3", lambda m: m.update(phri_experiment={"experiment": 3}), "phri_experiment"),
    ],
)
def test_metadata_of_the_wrong_type_names_the_field(tmp_path, name, edit, field):
    refuses(with_meta(tmp_path, f"{name}.npz", edit), field)


def test_per_joint_signals_must_be_ticks_by_n(tmp_path):
    src = small_log().save(tmp_path / "src.npz")
    arrays = arrays_of(src)
    arrays["q_true"] = arrays["q_true"][:, 0]
    bad = tmp_path / "oned.npz"
    np.savez(bad, **arrays)
    refuses(bad, "q_true")


@pytest.mark.parametrize(
    "edit",
    [
        lambda m: m.update(dt=0),
        lambda m: m.update(n="two"),
        lambda m: m.update(n=10**6),
        lambda m: m.update(phri_experiment={"experiment": 2, "setup": "A"}),
    ],
)
def test_plot_of_a_bad_log_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, edit):
    bad = with_meta(tmp_path, "bad.npz", edit)
    out = tmp_path / "figures"
    assert main(["plot", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.npz" in err and "Traceback" not in err
    assert not out.exists()


def test_plot_does_not_touch_a_users_files_in_out(tmp_path, capsys):
    log = small_log().save(tmp_path / "run.npz")
    out = tmp_path / "mine"
    out.mkdir()
    for name in (".phri-write-test", ".phri_probe", "tmp"):
        (out / name).write_text("keep me")
    before = {p.name: p.read_text() for p in out.iterdir()}
    main(["plot", str(log), "--out", str(out)])
    after = {p.name: p.read_text() for p in out.iterdir() if p.name in before}
    assert after == before


@pytest.mark.parametrize("empty", ["", "  "])
def test_plot_refuses_an_empty_out(tmp_path, capsys, monkeypatch, empty):
    log = small_log().save(tmp_path / "run.npz")
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(SystemExit) as info:
        main(["plot", str(log), "--out", empty])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "--out" in err[-1] and "empty" in err[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# ---------------------------------------------------------------------------------- limits


def limits_file(tmp_path: Path, text: str | bytes) -> Path:
    p = tmp_path / "limits.json"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def good_limits() -> dict:
    return json.loads((Path(phri.__file__).parent / "data" / "iso_ts_15066.json").read_text())


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: d.update(aliases={"x": ["hand"]}), "aliases"),
        (lambda d: d.update(aliases={"x": {"a": 1}}), "aliases"),
        (lambda d: d.update(aliases={"x": "nowhere"}), "aliases"),
    ],
)
def test_limits_alias_targets_must_be_region_names(tmp_path, edit, field):
    data = good_limits()
    if "aliases" not in data:
        pytest.skip("the shipped table has no aliases")
    edit(data)
    p = limits_file(tmp_path, json.dumps(data))
    with pytest.raises(phri.PhriError, match=field) as info:
        load_limits(p)
    assert "limits.json" in str(info.value)


def test_limits_deep_nesting_huge_integers_overflow_and_bad_utf8(tmp_path):
    deep = limits_file(tmp_path, "[" * 100_000 + "]" * 100_000)
    with pytest.raises(phri.PhriError, match=r"limits\.json"):
        load_limits(deep)
    data = good_limits()
    region = next(iter(data["regions"]))
    key = next(iter(data["regions"][region]))
    text = json.dumps(data).replace(
        json.dumps({key: data["regions"][region][key]})[1:-1], f'"{key}": {"9" * 400}', 1
    )
    with pytest.raises(phri.PhriError, match=r"limits.json.*integer 9999.*too large") as info:
        load_limits(limits_file(tmp_path, text))
    assert type(info.value) is phri.PhriError
    text = json.dumps(data).replace(
        json.dumps({key: data["regions"][region][key]})[1:-1], f'"{key}": 1e308', 1
    )
    try:
        table = load_limits(limits_file(tmp_path, text))
    except phri.PhriError as exc:
        assert "limits.json" in str(exc)
    else:  # accepted: every limit it reports is finite
        for r in table.regions.values():
            for v in vars(r).values():
                if isinstance(v, float):
                    assert np.isfinite(v)
    with pytest.raises(phri.PhriError, match=r"limits.json.*UTF-8"):
        load_limits(limits_file(tmp_path, b'{"format": "\xff\xfe"}'))


# ------------------------------------------------------------------------------- scenarios


@pytest.mark.parametrize(
    ("toml", "field"),
    [
        ("[world]\nsubsteps = 1000000000\n", "world.substeps"),
        ("[world]\nsubsteps = 1e9\n", "world.substeps"),
        ("duration = 1e308\n", "duration"),
        ("[controller]\ndt = 5e-324\n", "controller.dt"),
        ("[world]\ndt = 5e-324\n", "dt"),
        ("duration = inf\n", "duration"),
        ("duration = nan\n", "duration"),
        ("duration = 99999999999999999999\n", "duration"),
        ('duration = "long"\n', "duration"),
        ("[robot]\nlengths = [" + ", ".join(["0.1"] * 100_000) + "]\n", "robot.lengths"),
        ("[robot]\nn = 100000\n", "robot"),
        ("[robot]\nlengths = [[[[[[[[[[0.1]]]]]]]]]]\n", "robot.lengths"),
        ('name = "' + "x" * 100_000 + '"\n', "name"),
    ],
)
def test_toml_fields_are_typed_and_ranged_before_anything_is_built(tmp_path, toml, field):
    p = tmp_path / "scenario.toml"
    p.write_text(toml)
    with pytest.raises(phri.PhriError) as info:
        sim.Scenario.from_toml(p)
    message = str(info.value)
    assert "scenario.toml" in message and field in message, message


def test_toml_with_invalid_utf8_or_syntax_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(b'name = "\xff"\n')
    with pytest.raises(phri.PhriError, match=r"bad\.toml"):
        sim.Scenario.from_toml(p)
    p.write_text("[world\n")
    with pytest.raises(phri.PhriError, match=r"bad\.toml"):
        sim.Scenario.from_toml(p)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 10_000 + "]" * 10_000 + "\n")
    with pytest.raises(phri.PhriError, match=r"deep\.toml"):
        sim.Scenario.from_toml(deep)
