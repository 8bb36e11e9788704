"""The gait file loader, the library's compatibility checks and eq. (3) interpolation."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from jump_planner.gait_file import GaitFileError, load_gait, save_gait
from jump_planner.gait_library import DistanceOutOfRangeError, GaitLibrary, GaitLibraryError

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
MODEL = PlanarModel()


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS_DIR, MODEL)


def rewrite(src: Path, dst: Path, **changes) -> Path:
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    for key, value in changes.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    np.savez(dst, **arrays)
    return dst


def test_library_loads_with_all_kinds(library):
    assert library.kinds() == ("periodic", "start", "stop")
    for kind in library.kinds():
        assert library.distances_m(kind) == pytest.approx((0.6, 0.7, 0.8, 0.9))
    assert library.range_m() == pytest.approx((0.6, 0.9))


def test_file_readable_with_numpy_alone():
    with np.load(GAITS_DIR / "periodic_D0.60.npz", allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        assert data["q"].shape == (data["t"].shape[0], 7)
        assert data["tau"].shape == (data["t"].shape[0], 4)
        assert data["contact"].dtype == bool
    assert meta["kind"] == "periodic"
    assert meta["model_digest"] == MODEL.params.digest()
    assert meta["solver"]["name"] == "ipopt"
    assert "solve_time_s" in meta["solver"]
    assert meta["settings"]["cost"] == {"joint_position_weight": 1.0, "torque_weight": 0.005}


def test_save_load_round_trip(tmp_path):
    gait = load_gait(GAITS_DIR / "periodic_D0.70.npz", MODEL)
    path = save_gait(gait, tmp_path / "periodic_D0.70.npz")
    again = load_gait(path, MODEL)
    np.testing.assert_array_equal(again.q, gait.q)
    assert again.meta == gait.meta


SRC = GAITS_DIR / "periodic_D0.60.npz"


def _bad_time():
    with np.load(SRC) as d:
        t = d["t"].copy()
    t[10] = t[9]
    return t


def _with(name, edit):
    with np.load(SRC) as d:
        a = d[name].copy()
    edit(a)
    return a


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"tau": None}, "missing arrays"),
        ({"q": np.zeros((5, 7))}, "'q' has shape"),
        ({"dq": _with("dq", lambda a: a.__setitem__((3, 4), np.nan))}, "non-finite"),
        ({"t": _bad_time()}, "not strictly increasing"),
        ({"tau": _with("tau", lambda a: a.__setitem__((7, 1), 40.0))}, "torque"),
        ({"q": _with("q", lambda a: a.__setitem__((7, 4), -0.5))}, "range"),
        ({"dq": _with("dq", lambda a: a.__setitem__((7, 3), 25.0))}, "speed"),
        ({"f": _with("f", lambda a: a.__setitem__((500, 1), 50.0))}, "without contact"),
        ({"f": _with("f", lambda a: a.__setitem__((3, 0), 400.0))}, "friction cone"),
        ({"contact": np.zeros((10, 2))}, "shape"),
        ({"meta": np.array("{not json")}, "JSON"),
    ],
)
def test_loader_rejects_bad_files(tmp_path, changes, message):
    path = rewrite(SRC, tmp_path / "periodic_D0.60.npz", **changes)
    with pytest.raises(GaitFileError, match=message) as info:
        load_gait(path, MODEL)
    assert str(path) in str(info.value)


def test_loader_rejects_a_stale_model_digest(tmp_path):
    gait = load_gait(SRC, MODEL)
    gait.meta["model_digest"] = "0123456789abcdef"
    path = save_gait(gait, tmp_path / "periodic_D0.60.npz")
    with pytest.raises(GaitFileError, match="model digest"):
        load_gait(path, MODEL)


def test_library_rejects_incompatible_gaits(tmp_path):
    for name in ("periodic_D0.60.npz", "periodic_D0.70.npz"):
        shutil.copy(GAITS_DIR / name, tmp_path / name)
    GaitLibrary.load(tmp_path, MODEL)  # compatible as copied
    gait = load_gait(tmp_path / "periodic_D0.70.npz", MODEL)
    gait.meta["phases"][0]["duration_s"] = 0.2
    save_gait(gait, tmp_path / "periodic_D0.70.npz")
    with pytest.raises(GaitLibraryError, match="phases"):
        GaitLibrary.load(tmp_path, MODEL)


def test_library_rejects_shorter_gait(tmp_path):
    shutil.copy(GAITS_DIR / "periodic_D0.60.npz", tmp_path / "periodic_D0.60.npz")
    gait = load_gait(GAITS_DIR / "periodic_D0.70.npz", MODEL)
    for name in ("t", "q", "dq", "tau", "f", "contact"):
        setattr(gait, name, getattr(gait, name)[:-5])
    save_gait(gait, tmp_path / "periodic_D0.70.npz")
    with pytest.raises(GaitLibraryError, match="samples"):
        GaitLibrary.load(tmp_path, MODEL)


def test_library_rejects_misnamed_file(tmp_path):
    shutil.copy(GAITS_DIR / "periodic_D0.60.npz", tmp_path / "periodic_D0.80.npz")
    with pytest.raises(GaitLibraryError, match="not what its name says"):
        GaitLibrary.load(tmp_path, MODEL)


def test_empty_directory_is_an_error(tmp_path):
    with pytest.raises(GaitLibraryError, match="no periodic gait"):
        GaitLibrary.load(tmp_path, MODEL)


@pytest.mark.parametrize("kind", ["periodic", "start", "stop"])
def test_interpolation_reproduces_library_gaits(library, kind):
    for gait in library.gaits[kind]:
        got = library.interpolate(gait.distance_m, kind)
        np.testing.assert_allclose(got.q, gait.q, atol=1e-12)
        np.testing.assert_allclose(got.tau, gait.tau, atol=1e-12)


def test_interpolation_is_eq3(library):
    low, high = library.gaits["periodic"][1], library.gaits["periodic"][2]
    got = library.interpolate(0.775)
    gamma = (0.775 - 0.7) / 0.1
    for name in ("q", "dq", "tau", "f"):
        np.testing.assert_allclose(getattr(got, name),
                                   (1 - gamma) * getattr(low, name) + gamma * getattr(high, name))
    np.testing.assert_array_equal(got.contact, low.contact)
    assert got.distance_m == 0.775
    assert got.meta["interpolated_between_m"] == [0.7, 0.8]
    # The interpolated cycle still covers exactly its distance and stays within the limits.
    assert got.q[-1, 0] - got.q[0, 0] == pytest.approx(0.775)


@pytest.mark.parametrize("distance", [0.61, 0.67, 0.78, 0.86, 0.899])
def test_interpolated_gaits_pass_the_validator(library, distance):
    from jump_planner.gait_file import validate_gait

    for kind in library.kinds():
        validate_gait(library.interpolate(distance, kind), MODEL)


@pytest.mark.parametrize("distance", [0.59, 0.91, 1.2, -0.1, float("nan")])
def test_outside_the_range_is_a_clear_error(library, distance):
    with pytest.raises(DistanceOutOfRangeError, match="stop on the current stone"):
        library.interpolate(distance)
