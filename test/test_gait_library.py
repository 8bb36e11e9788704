"""The gait file loader, the library's compatibility checks and eq. (3) interpolation."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.planar_model import PlanarModel
from jump_planner.gait_file import (
    GaitFileError,
    GroundForceLimits,
    load_gait,
    project_force_limits,
    save_gait,
    validate_gait,
)
from jump_planner.gait_library import (
    BOUNDARY_STATE_TOLERANCE,
    BOUNDARY_TOLERANCE_MARGIN,
    GAIT_FILE_PATTERN,
    DistanceOutOfRangeError,
    GaitLibrary,
    GaitLibraryError,
)
from jump_planner.trajopt_settings import load_trajopt_settings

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
    assert library.kinds() == JUMP_REFERENCE_KINDS
    assert set(JUMP_REFERENCE_KINDS) == {"periodic", "start", "stop"}
    for kind in library.kinds():
        assert library.distances_m(kind) == pytest.approx((0.6, 0.7, 0.8, 0.9))
    assert library.range_m() == pytest.approx((0.6, 0.9))


def test_file_readable_with_numpy_alone():
    with np.load(GAITS_DIR / "periodic_D0.60.npz", allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        assert data["q"].shape == (data["t"].shape[0], PlanarModel.NQ)
        assert data["tau"].shape == (data["t"].shape[0], PlanarModel.NU)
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
        ({"tau": _with("tau", lambda a: a.__setitem__((7, 1), 40.0))},
         "front_calf motor torque 40.000 N m over its limit at sample 7"),
        ({"q": _with("q", lambda a: a.__setitem__((7, 6), 0.5))},
         "joint rear_calf above its range at sample 7"),
        ({"dq": _with("dq", lambda a: a.__setitem__((7, 3), 25.0))},
         "joint front_thigh speed 25.000 rad/s over its limit at sample 7"),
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
    GaitLibrary.load(tmp_path, MODEL, required_kinds=("periodic",))  # compatible as copied
    gait = load_gait(tmp_path / "periodic_D0.70.npz", MODEL)
    gait.meta["joint_reference_rad"][0] += 0.1
    gait.meta["settings"]["cost"]["torque_weight"] = 0.01
    save_gait(gait, tmp_path / "periodic_D0.70.npz")
    with pytest.raises(GaitLibraryError, match="different meta 'settings'"):
        GaitLibrary.load(tmp_path, MODEL, required_kinds=("periodic",))


def test_library_rejects_shorter_gait(tmp_path):
    shutil.copy(GAITS_DIR / "periodic_D0.60.npz", tmp_path / "periodic_D0.60.npz")
    gait = load_gait(GAITS_DIR / "periodic_D0.70.npz", MODEL)
    for name in ("t", "q", "dq", "tau", "f", "contact"):
        setattr(gait, name, getattr(gait, name)[:-5])
    gait.meta["phases"][-1]["duration_s"] -= 0.005  # the shorter file is itself consistent
    save_gait(gait, tmp_path / "periodic_D0.70.npz")
    with pytest.raises(GaitLibraryError, match="samples"):
        GaitLibrary.load(tmp_path, MODEL, required_kinds=("periodic",))


def test_library_rejects_misnamed_file(tmp_path):
    shutil.copy(GAITS_DIR / "periodic_D0.60.npz", tmp_path / "periodic_D0.80.npz")
    with pytest.raises(GaitLibraryError, match="not what its name says"):
        GaitLibrary.load(tmp_path, MODEL)


def test_empty_directory_is_an_error(tmp_path):
    with pytest.raises(GaitLibraryError, match="no periodic gait"):
        GaitLibrary.load(tmp_path, MODEL)


def test_a_missing_directory_is_reported_as_missing(tmp_path):
    with pytest.raises(GaitLibraryError, match=r"no_gaits_here: no such gait directory$"):
        GaitLibrary.load(tmp_path / "no_gaits_here", MODEL)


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


# ---- unreadable files: always a GaitFileError naming the file --------------------------------


def _truncated(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _corrupted(data: bytes) -> bytes:
    damaged = bytearray(data)
    damaged[3000:3100] = bytes(100)  # inside the first compressed member: CRC fails
    return bytes(damaged)


@pytest.mark.parametrize(
    "damage", [_truncated, _corrupted, lambda data: data[:30]],
    ids=["truncated", "corrupted", "header_only"],
)
def test_unreadable_files_are_gait_file_errors(tmp_path, damage):
    path = tmp_path / "periodic_D0.60.npz"
    path.write_bytes(damage(SRC.read_bytes()))
    with pytest.raises(GaitFileError, match="cannot read gait file") as info:
        load_gait(path, MODEL)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "content", [b"", b"not a gait file" * 10, (GAITS_DIR / "README.md").read_bytes()],
    ids=["empty", "junk", "readme"],
)
def test_a_file_that_is_no_npz_is_not_a_gait_file(tmp_path, content):
    # Not numpy's "pickled data" message: nothing here is a pickle.
    path = tmp_path / "periodic_D0.60.npz"
    path.write_bytes(content)
    with pytest.raises(GaitFileError) as info:
        load_gait(path, MODEL)
    assert str(info.value) == f"{path}: not a gait file (.npz archive expected)"


def test_a_missing_file_and_a_single_array_are_gait_file_errors(tmp_path):
    with pytest.raises(GaitFileError, match="cannot read gait file"):
        load_gait(tmp_path / "periodic_D0.60.npz", MODEL)
    npy = tmp_path / "periodic_D0.60.npy"
    np.save(npy, np.zeros(3))
    with pytest.raises(GaitFileError, match=r"not an \.npz archive") as info:
        load_gait(npy, MODEL)
    assert str(npy) in str(info.value)


def test_a_truncated_file_in_a_library_names_it(tmp_path):
    for path in GAITS_DIR.glob("*_D0.60.npz"):
        shutil.copy(path, tmp_path / path.name)
    broken = tmp_path / "stop_D0.60.npz"
    broken.write_bytes(_truncated(broken.read_bytes()))
    with pytest.raises(GaitFileError, match="cannot read") as info:
        GaitLibrary.load(tmp_path, MODEL)
    assert str(broken) in str(info.value)


# ---- meta: types and ranges checked before use ---------------------------------------------


def _set(key, value):
    return lambda meta: meta.__setitem__(key, value)


def _phase(n, key, value):
    return lambda meta: meta["phases"][n].__setitem__(key, value)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_set("sample_step_s", 0.0), "'sample_step_s' must be a finite number > 0"),
        (_set("sample_step_s", -0.001), "'sample_step_s' must be a finite number > 0"),
        (_set("sample_step_s", float("nan")), "'sample_step_s' must be a finite number > 0"),
        (_set("sample_step_s", "0.001"), "'sample_step_s' must be a finite number > 0"),
        (_set("knot_step_s", True), "'knot_step_s' must be a finite number > 0"),
        (_set("knot_step_s", 0.0045), "not a multiple of sample_step_s"),
        (_set("friction_coefficient", 0.0), "'friction_coefficient' must be a finite number > 0"),
        (_set("friction_coefficient", None), "'friction_coefficient' must be a finite number > 0"),
        (_set("normal_force_max_n", float("inf")), "'normal_force_max_n' must be a finite number"),
        (_set("normal_force_max_n", -1.0), "'normal_force_max_n' must be a finite number > 0"),
        (_set("distance_m", 0.61), "meta distance 0.61 != distance_m 0.6"),
        (_set("format_version", "1"), "format_version '1' is not 1"),
        (_set("kind", "jump"), "kind 'jump' is not one of"),
        (_set("model_digest", 7), "'model_digest' must be a string"),
        (_set("solver", "ipopt"), "'solver' must be a JSON object"),
        (_set("settings", []), "'settings' must be a JSON object"),
        (_set("phases", {}), "'phases' must be a non-empty list"),
        (_set("phases", []), "'phases' must be a non-empty list"),
        (_set("phases", ["front_contact"]), r"'phases\[0\]' must be an object"),
        (lambda meta: meta["phases"][1].pop("duration_s"), r"'phases\[1\]' must be an object"),
        (_phase(2, "name", "hop"), "unknown phase 'hop'"),
        (_phase(0, "rear_contact", True), "are not those of front_contact"),
        (_phase(1, "start_s", 0.09), "starts at 0.09 s, the previous phase ends at 0.08 s"),
        (_phase(1, "duration_s", -0.1), "duration > 0"),
        (_phase(3, "first_sample", "280"), "first_sample '280' is not the sample"),
        (_phase(3, "first_sample", 281), "first_sample 281 is not the sample"),
        (_phase(3, "duration_s", 0.2), "phases' end at 0.48"),
        (lambda meta: meta["phases"].reverse(), "starts at 0.28 s, the previous phase ends at 0"),
        (lambda meta: meta.pop("solver"), r"meta lacks \['solver'\]"),
    ],
)
def test_loader_rejects_bad_meta(tmp_path, edit, message):
    gait = load_gait(SRC, MODEL)
    edit(gait.meta)
    path = save_gait(gait, tmp_path / "periodic_D0.60.npz")
    with pytest.raises(GaitFileError, match=message) as info:
        load_gait(path, MODEL)
    assert str(path) in str(info.value)


def test_phases_must_match_the_contact_array(tmp_path):
    gait = load_gait(SRC, MODEL)
    flight = gait.meta["phases"][3]["first_sample"]
    gait.contact[flight + 10, 1] = True  # rear contact in the middle of the flight
    gait.f[flight + 10] = 0.0
    path = save_gait(gait, tmp_path / "periodic_D0.60.npz")
    with pytest.raises(GaitFileError, match=r"'phases\[3\]': 'contact' differs from the flight"):
        load_gait(path, MODEL)


def test_a_negative_distance_is_refused(tmp_path):
    gait = load_gait(SRC, MODEL)
    gait.distance_m = -0.6
    gait.meta["distance_m"] = -0.6
    path = save_gait(gait, tmp_path / "periodic_D0.60.npz")
    with pytest.raises(GaitFileError, match="'distance_m' must be a finite number > 0"):
        load_gait(path, MODEL)


# ---- ground force limits: the project's, not the file's --------------------------------------


def test_project_force_limits_are_the_trajopt_settings():
    settings = load_trajopt_settings()
    limits = project_force_limits()
    assert limits == GroundForceLimits(settings.friction_coefficient,
                                       settings.normal_force_min_n, settings.normal_force_max_n)
    assert (limits.friction_coefficient, limits.normal_force_max_n) == (0.6, 500.0)


@pytest.mark.parametrize(
    ("key", "claim", "message"),
    [
        ("friction_coefficient", 10.0, "'friction_coefficient' 10.0 is looser than the project"),
        ("normal_force_max_n", 1e9, "'normal_force_max_n' 1000000000.0 is looser"),
    ],
)
def test_a_file_claiming_looser_limits_is_refused(tmp_path, key, claim, message):
    gait = load_gait(SRC, MODEL)
    gait.meta[key] = claim
    path = save_gait(gait, tmp_path / "periodic_D0.60.npz")
    with pytest.raises(GaitFileError, match=message):
        load_gait(path, MODEL)
    # The library loader checks against the project's limits too.
    for other in GAITS_DIR.glob("*_D0.60.npz"):
        if other.name != path.name:
            shutil.copy(other, tmp_path / other.name)
    with pytest.raises(GaitFileError, match=message):
        GaitLibrary.load(tmp_path, MODEL)


def test_forces_are_checked_against_the_project_limits_not_the_files():
    gait = load_gait(SRC, MODEL)
    worst_ratio = max(np.max(np.abs(gait.f[gait.contact[:, leg], 2 * leg])
                             / gait.f[gait.contact[:, leg], 2 * leg + 1].clip(1e-9))
                      for leg in range(2))
    peak_fz = max(gait.f[:, 1].max(), gait.f[:, 3].max())
    assert worst_ratio == pytest.approx(0.6, abs=1e-3) and peak_fz == pytest.approx(500.0, abs=0.1)
    # A project with tighter limits refuses the file: its claims are looser ...
    with pytest.raises(GaitFileError, match="looser than the project"):
        validate_gait(gait, MODEL, GroundForceLimits(0.5, 0.0, 500.0))
    # ... and, were the claims tight, its forces are outside them.
    gait.meta["friction_coefficient"] = 0.5
    with pytest.raises(GaitFileError, match=r"friction cone mu = 0\.5"):
        validate_gait(gait, MODEL, GroundForceLimits(0.5, 0.0, 500.0))
    gait.meta["friction_coefficient"], gait.meta["normal_force_max_n"] = 0.6, 400.0
    with pytest.raises(GaitFileError, match=r"normal force 500.00 N outside \[0.0, 400.0\]"):
        validate_gait(gait, MODEL, GroundForceLimits(0.6, 0.0, 400.0))
    gait.meta["normal_force_max_n"] = 500.0
    validate_gait(gait, MODEL, GroundForceLimits(0.6, 0.0, 500.0))
    # A force over the project's bound is refused, whatever the file claims for itself.
    i = int(np.flatnonzero(gait.contact[:, 0])[5])
    gait.f[i, 1] = 600.0
    with pytest.raises(GaitFileError, match=r"normal force 600.00 N outside \[0.0, 500.0\]"):
        validate_gait(gait, MODEL)
    gait.meta["normal_force_max_n"] = 1e9
    with pytest.raises(GaitFileError, match="looser than the project"):
        validate_gait(gait, MODEL)


# ---- compatibility across kinds ------------------------------------------------------------


@pytest.fixture
def trio(tmp_path):
    """A one-distance library (periodic, start, stop of 0.6 m) in tmp_path."""
    for path in GAITS_DIR.glob("*_D0.60.npz"):
        shutil.copy(path, tmp_path / path.name)
    assert GaitLibrary.load(tmp_path, MODEL).kinds() == JUMP_REFERENCE_KINDS
    return tmp_path


def _edit_saved(path, edit):
    gait = load_gait(path, MODEL)
    edit(gait)
    save_gait(gait, path)


def _shift(name, index, delta):
    def edit(gait):
        getattr(gait, name)[index] += delta
    return edit


@pytest.mark.parametrize(
    ("file", "edit", "message"),
    [
        ("start_D0.60.npz", _shift("q", (slice(None), 0), 0.01), r"ends 1.00e-02 away .* q\[0\]"),
        ("start_D0.60.npz", _shift("q", (-1, 1), 1e-4), r"ends 1.00e-04 away .* q\[1\]"),
        ("start_D0.60.npz", _shift("dq", (-1, 0), 0.05), r"ends 5.00e-02 away .* dq\[0\]"),
        ("stop_D0.60.npz", _shift("q", (slice(None), 0), -0.02), r"begins 2.00e-02 away .* q\[0\]"),
        ("stop_D0.60.npz", _shift("dq", (0, 2), 0.1), r"begins 1.00e-01 away .* dq\[2\]"),
        ("periodic_D0.60.npz", _shift("q", (slice(None), 0), 0.01), "ends 1.00e-02 away"),
        ("stop_D0.60.npz",
         lambda g: g.meta["settings"]["geometry"].__setitem__("knee_clearance_m", 0.02),
         "different meta 'settings'"),
        ("start_D0.60.npz", lambda g: g.meta.__setitem__("foot_span_m", 0.37),
         "different meta 'foot_span_m'"),
    ],
)
def test_kinds_must_join_and_share_their_source(trio, file, edit, message):
    _edit_saved(trio / file, edit)
    with pytest.raises(GaitLibraryError, match=message) as info:
        GaitLibrary.load(trio, MODEL)
    assert str(trio) in str(info.value)


def test_a_shift_within_the_solver_tolerance_is_accepted(trio):
    _edit_saved(trio / "start_D0.60.npz", _shift("q", (-1, 0), 2e-6))
    GaitLibrary.load(trio, MODEL)


def test_the_model_digest_must_agree_across_kinds():
    library = GaitLibrary.load(GAITS_DIR, MODEL)
    gaits = [g for items in library.gaits.values() for g in items]
    stop = next(g for g in gaits if g.kind == "stop")
    stop.meta["model_digest"] = "ffff"  # in memory: load_gait would refuse it already
    with pytest.raises(GaitLibraryError, match="different meta 'model_digest'"):
        GaitLibrary.from_gaits(gaits)


@pytest.mark.parametrize("kind", ["start", "stop"])
def test_a_library_lacking_a_kind_is_refused(trio, kind):
    (trio / f"{kind}_D0.60.npz").unlink()
    with pytest.raises(GaitLibraryError, match=f"no {kind} gait"):
        GaitLibrary.load(trio, MODEL)
    assert GaitLibrary.load(trio, MODEL, required_kinds=("periodic",)).kinds() == tuple(
        k for k in JUMP_REFERENCE_KINDS if k != kind)


def test_start_and_stop_for_other_distances_are_refused(trio):
    shutil.copy(GAITS_DIR / "periodic_D0.70.npz", trio / "periodic_D0.70.npz")
    with pytest.raises(GaitLibraryError, match="start gaits are for D"):
        GaitLibrary.load(trio, MODEL)


def test_file_names_are_those_of_the_wire_kinds():
    for kind in JUMP_REFERENCE_KINDS:
        match = GAIT_FILE_PATTERN.match(f"{kind}_D0.65.npz")
        assert match is not None and match.groups() == (kind, "0.65")
    for name in ("walk_D0.65.npz", "periodic_D0.6.npz", "xperiodic_D0.65.npz",
                 "periodic_D0.65.npz.bak"):
        assert GAIT_FILE_PATTERN.match(name) is None


def test_the_boundary_tolerance_leaves_margin_over_the_solver_tolerance():
    constr_viol_tol = load_trajopt_settings().ipopt_options["constr_viol_tol"]
    assert BOUNDARY_STATE_TOLERANCE >= BOUNDARY_TOLERANCE_MARGIN * constr_viol_tol
