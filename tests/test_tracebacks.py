"""Issue 27, item 7: damaged or hostile input is a one-line error (exit code 2) naming the
problem, never a traceback from deep inside a library."""

import json
import os
import shutil

import pytest
from test_hardening import _one_line_error

from cagegrasp.errors import InputError
from cagegrasp.fileio import parse_json_text
from cagegrasp.planner.cli import main

HANDS = os.path.join(os.path.dirname(__file__), "data", "hands")
HUGE = "1" + "0" * 400  # 10**400 written out: Python reads it, no float holds it


# -- 6. numbers JSON cannot hold, in hand files (and every other JSON input) ---------------------
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"a": NaN}', r"x.json: a: not finite \(NaN"),
        ('{"a": [1, {"b": Infinity}]}', r"x.json: a\[1\]\.b: not finite \(Infinity"),
        ('{"a": -Infinity}', r"a: not finite \(-Infinity"),
        ('{"a": 1e999}', r"a: number out of range \(1e999\)"),
        ('{"a": -1e999}', r"a: number out of range \(-1e999\)"),
        ('{"a": {"b": [0, ' + HUGE + "]}}", r"a\.b\[1\]: number out of range \(an integer of 401"),
        ("NaN", r"^x.json: not finite"),
    ],
)
def test_json_refuses_numbers_it_cannot_hold_naming_the_field(text, message):
    with pytest.raises(InputError, match=message):
        parse_json_text(text, "x.json")


def test_json_keeps_the_numbers_it_can_hold():
    data = parse_json_text('{"a": 1e308, "b": -1e308, "c": 123456789012345678901234567890}', "x")
    assert data == {"a": 1e308, "b": -1e308, "c": 123456789012345678901234567890}


@pytest.fixture
def urdf_hand(tmp_path):
    shutil.copy(os.path.join(HANDS, "prismatic_jaw.urdf"), tmp_path)
    with open(os.path.join(HANDS, "prismatic_jaw.hand.json")) as fh:
        return tmp_path, json.load(fh)


@pytest.mark.parametrize(
    ("field", "literal", "message"),
    [
        ("depth", HUGE, "depth: number out of range (an integer of 401 digits)"),
        ("depth", "NaN", "depth: not finite (NaN"),
        ("pregrasp", "Infinity", "pregrasp: not finite (Infinity"),
        ("compliance", "-Infinity", "compliance: not finite (-Infinity"),
        ("depth", "1e999", "depth: number out of range (1e999)"),
        ("tau_max", HUGE, "tau_max: number out of range"),
        ("preshape", '{"slide0": NaN}', "preshape.slide0: not finite"),
        ("centre", "[1e308, 0, 0]", "centre: each component must be within 2 m"),
        ("approach", f"[0, 0, {HUGE}]", "approach[2]: number out of range"),
        ("depth", "1e300", "depth: must be a length of 0-2 m, got 1e+300"),
    ],
)
def test_hand_description_numbers_are_one_line_errors(urdf_hand, capsys, field, literal, message):
    folder, desc = urdf_hand
    desc.pop(field, None)
    text = json.dumps(desc)[:-1] + f', "{field}": {literal}}}'
    path = folder / "h.hand.json"
    path.write_text(text)
    assert main(["plan", "box", "--hand", str(path), "--samples", "2", "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, "h.hand.json", message)


def test_a_huge_direction_is_still_a_direction(urdf_hand):
    from cagegrasp.objects.urdf_hand import urdf_hand_from_dict

    folder, desc = urdf_hand
    hand = urdf_hand_from_dict({**desc, "approach": [1e308, 1e308, 0]}, base_dir=str(folder))
    assert hand.approach == pytest.approx((2**-0.5, 2**-0.5, 0.0))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"preset": "three", "tip_radius": ' + HUGE + "}", "tip_radius: number out of range"),
        ('{"preset": "three", "tau_max": NaN}', "tau_max: not finite"),
        ('{"preset": "parallel", "stroke": ' + HUGE + "}", "stroke: number out of range"),
        ('{"preset": "parallel", "stroke": Infinity}', "stroke: not finite"),
        ('{"preset": "three", "fingers": ' + HUGE + "}", "fingers: number out of range"),
    ],
)
def test_hand_file_numbers_are_one_line_errors(tmp_path, capsys, text, message):
    path = tmp_path / "g.json"
    path.write_text(text)
    assert main(["plan", "box", "--hand", str(path), "--samples", "2", "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, "g.json", message)


def test_hand_checks_do_not_overflow_on_huge_integers():
    from cagegrasp.objects.hands import hand_from_dict

    for data, message in (
        ({"preset": "three", "tip_radius": 10**400}, "tip_radius must be a length"),
        ({"preset": "parallel", "stroke": 10**400}, "stroke must be a length"),
        ({"preset": "three", "tau_max": 10**400}, "tau_max must be a number"),
    ):
        with pytest.raises(InputError, match=message) as info:
            hand_from_dict(data)
        assert len(str(info.value)) < 120  # the value shortened, not 400 digits


# -- 1. damaged result files: report leaves them out, bench runs their tasks again --------------
SMALL_SUITE = (
    'name = "tiny"\nsamples = 2\ntop = 2\n[settings]\ntable = false\ndirections = "uniform:6"\n'
    '[[objects]]\nnames = ["box", "sphere"]\n[[hands]]\nnames = ["three"]\n'
)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A suite's results folder, its tasks run in this process (two tasks, about a second)."""
    from cagegrasp.planner.bench import ResultStore, load_suite
    from cagegrasp.planner.bench.task import run_task

    base = tmp_path_factory.mktemp("bench")
    (base / "s.toml").write_text(SMALL_SUITE)
    suite = load_suite(str(base / "s.toml"))
    store = ResultStore(str(base / "res"))
    store.write_suite(suite)
    for task in suite.tasks:
        store.put(task.key, task.spec, run_task(task.spec))
    return base, suite


def _edit(change):
    def make(text):
        data = json.loads(text)
        change(data)
        return json.dumps(data)

    return make


def _set_min(value):
    return _edit(lambda d: d["top"][0].__setitem__("min", value))


def _literal_min(literal):
    """The first grasp's ``min`` written as ``literal`` (a JSON text Python's writer would
    not make)."""

    def make(text):
        data = json.loads(text)
        data["top"][0]["min"] = "@MIN@"
        return json.dumps(data).replace('"@MIN@"', literal)

    return make


#: (id, the damaged file from the good one's text (a str, bytes, or a callable of the path
#: making it), what the line must say)
DAMAGED = [
    ("truncated", lambda t: t[: len(t) // 2], "not valid JSON"),
    ("empty", lambda t: "", "empty file"),
    ("array", lambda t: "[1, 2]", "expected a JSON object (a task's result), got a list"),
    ("not-utf8", lambda t: b"\xff\xfe{\x00", "not UTF-8 text"),
    ("symlink", lambda t: ("link", "/etc/passwd"), "a symbolic link"),
    ("directory", lambda t: ("dir", None), "a directory"),
    ("missing-spec", _edit(lambda d: d.pop("spec")), "missing key 'spec'"),
    ("missing-count", _edit(lambda d: d["counts"].pop("evaluated")), "counts: missing key"),
    ("string-min", _set_min("x"), "top[0].min: expected a number"),
    ("huge-min", _set_min(1e308), "top[0].min: expected a number 0-1e+12, got 1e+308"),
    ("overflow-min", _literal_min("1e999"), "top[0].min: number out of range"),
    ("nan-min", _literal_min("NaN"), "top[0].min: not finite"),
    ("null-min", _edit(lambda d: d["top"][0].update(status="holds", min=None)), "top[0].min"),
    ("null-spec", _edit(lambda d: d.__setitem__("spec", None)), "spec: expected an object"),
    ("null-top", _edit(lambda d: d.__setitem__("top", None)), "top: expected a list, got null"),
    ("null-counts", _edit(lambda d: d.__setitem__("counts", None)), "counts: expected an object"),
    ("huge-int", _literal_min(HUGE), "top[0].min: number out of range (an integer of 401"),
    ("huge-count", _edit(lambda d: d["counts"].__setitem__("evaluated", 10**300)), "evaluated"),
    ("deep", lambda t: "[" * 100000, "nested too deeply"),
    ("label-number", _edit(lambda d: d["spec"].__setitem__("label", 5)), "spec.label"),
    ("bad-status", _edit(lambda d: d.__setitem__("status", "great")), "status: expected 'ok'"),
    ("other-task", _edit(lambda d: d.__setitem__("task", "0" * 24)), "not the file's name"),
    ("negative-time", _edit(lambda d: d["timings"].__setitem__("wall_s", -1)), "timings.wall_s"),
]


def _damage(folder, suite, make) -> str:
    """Copy of the results with the first task's result damaged; its path."""
    path = os.path.join(folder, "results", f"{suite.tasks[0].key}.json")
    with open(path) as fh:
        good = fh.read()
    os.remove(path)
    content = make(good)
    if isinstance(content, tuple):
        if content[0] == "link":
            os.symlink(content[1], path)
        else:
            os.mkdir(path)
    elif isinstance(content, bytes):
        with open(path, "wb") as fh:
            fh.write(content)
    else:
        with open(path, "w") as fh:
            fh.write(content)
    return path


#: The kinds ``report`` is run on in the default set (a report draws its pictures: a second
#: each); the reader meets every kind in the resume test, and ``-m slow`` reports them all.
REPORT_QUICK = ("truncated", "not-utf8", "symlink", "nan-min", "deep")


@pytest.mark.parametrize(
    ("kind", "make", "message"),
    [d if d[0] in REPORT_QUICK else pytest.param(*d, marks=pytest.mark.slow) for d in DAMAGED],
    ids=[d[0] for d in DAMAGED],
)
def test_report_leaves_out_a_damaged_result_in_one_line(
    results, tmp_path, capsys, kind, make, message
):
    base, suite = results
    folder = tmp_path / "res"
    shutil.copytree(base / "res", folder, symlinks=True)
    path = _damage(str(folder), suite, make)
    assert main(["report", str(folder), "-o", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"cagegrasp: warning: {path}: "), err
    assert message in err[0] and "Traceback" not in err[0], err
    rows = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[1].startswith("sphere,")  # the other task is reported
    assert "1 damaged result file left out" in (tmp_path / "out" / "index.html").read_text()


@pytest.mark.parametrize(("kind", "make", "message"), DAMAGED, ids=[d[0] for d in DAMAGED])
def test_resume_runs_a_damaged_results_task_again(results, tmp_path, kind, make, message):
    from cagegrasp.planner.bench import ResultStore

    base, suite = results
    folder = tmp_path / "res"
    shutil.copytree(base / "res", folder, symlinks=True)
    path = _damage(str(folder), suite, make)
    before = os.lstat(path)
    lines = []
    pending = ResultStore(str(folder)).resume(suite.tasks, lines.append)
    assert [t.key for t in pending] == [suite.tasks[0].key]  # the sound result is kept
    assert len(lines) == 1 and lines[0].startswith(f"{path}: ") and message in lines[0]
    assert lines[0].endswith("moved to " + os.path.basename(path) + ".damaged, the task runs again")
    assert not os.path.lexists(path)
    moved = os.lstat(path + ".damaged")  # moved, not deleted, not followed
    assert (moved.st_mode, moved.st_ino) == (before.st_mode, before.st_ino)


def test_report_of_only_damaged_results_is_a_one_line_error(results, tmp_path, capsys):
    base, suite = results
    folder = tmp_path / "res"
    shutil.copytree(base / "res", folder)
    for task in suite.tasks:
        with open(folder / "results" / f"{task.key}.json", "w") as fh:
            fh.write("{")
    assert main(["report", str(folder)]) == 2
    _one_line_error(capsys.readouterr().err, "no result reads back whole (2 damaged", "JSON")


def test_a_spec_changed_in_a_result_is_not_this_tasks(results, tmp_path):
    from cagegrasp.planner.bench import ResultStore

    base, suite = results
    folder = tmp_path / "res"
    shutil.copytree(base / "res", folder)
    path = folder / "results" / f"{suite.tasks[1].key}.json"
    data = json.loads(path.read_text())
    data["spec"]["samples"] = 3
    path.write_text(json.dumps(data))
    lines = []
    pending = ResultStore(str(folder)).resume(suite.tasks, lines.append)
    assert [t.key for t in pending] == [suite.tasks[1].key]
    assert "spec: not this task's" in lines[0]


@pytest.mark.slow  # a local cluster runs the two tasks again: 7 s
def test_bench_redoes_damaged_results_and_says_so(results, tmp_path, capsys):
    pytest.importorskip("distributed", reason="the 'bench' extra (dask.distributed)")
    from cagegrasp.planner.bench import ResultStore

    base, suite = results
    folder = tmp_path / "res"
    shutil.copytree(base / "res", folder)
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    link = folder / "results" / f"{suite.tasks[0].key}.json"
    link.unlink()
    link.symlink_to(target)  # a result written through it would replace the target
    (folder / "results" / f"{suite.tasks[1].key}.json").write_text("")
    suite_file = str(base / "s.toml")
    assert main(["bench", suite_file, "--out", str(folder), "--workers", "1", "--quiet"]) == 0
    cap = capsys.readouterr()
    warnings = cap.err.strip().splitlines()
    assert len(warnings) == 2 and all(w.startswith("cagegrasp: warning: ") for w in warnings)
    assert "a symbolic link" in warnings[0] and "empty file" in warnings[1]
    assert "0 done before, 2 ran (2 ok" in cap.out
    assert target.read_text() == "keep me\n"
    assert os.path.islink(str(link) + ".damaged")
    assert len(ResultStore(str(folder)).rows()) == 2  # both whole again


def test_report_into_a_file_is_a_one_line_error(results, tmp_path, capsys):
    base, _ = results
    afile = tmp_path / "afile"
    afile.write_text("")
    for out, message in ((afile, "File exists"), (afile / "x", "Not a directory")):
        assert main(["report", str(base / "res"), "-o", str(out)]) == 2
        _one_line_error(capsys.readouterr().err, f"-o {out}: cannot create the folder", message)


# -- 2. file names with $ in pictures (matplotlib reads $...$ as mathtext) ----------------------
DOLLAR_NAMES = ["a$b$", "a$^$", "p$\\q$", "c$_{$"]


def _box_mesh(path):
    import trimesh

    trimesh.creation.box((0.05, 0.04, 0.03)).export(str(path))


@pytest.mark.parametrize("name", DOLLAR_NAMES)
def test_show_draws_a_name_with_dollars_as_text(tmp_path, capsys, name):
    mesh = tmp_path / f"{name}.stl"
    _box_mesh(mesh)
    doc = tmp_path / f"{name}.json"
    plan = ["plan", str(mesh), "--units", "m", "--samples", "3", "--top", "1", "--jobs", "1"]
    assert main([*plan, "--no-table", "-o", str(doc), "--quiet"]) == 0
    assert main(["show", str(doc), "--top", "1", "--quiet"]) == 0, capsys.readouterr().err
    png = tmp_path / f"{name}.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plain_text_shows_every_character():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cagegrasp.planner.figures import plain_text

    fig = plt.figure()
    try:
        renderer = fig.canvas.get_renderer()
        for name in [*DOLLAR_NAMES, "a\\$b", "$$", "$"]:
            text = fig.text(0, 0, plain_text(name))
            clean, math = text._preprocess_math(text.get_text())
            assert (clean, math) == (name, False)  # shown as given, not as a formula
            text.get_window_extent(renderer)  # lays it out: no parse error
    finally:
        plt.close(fig)


def test_report_draws_names_with_dollars_as_text(tmp_path, capsys):
    from cagegrasp.planner.bench import ResultStore, load_suite
    from cagegrasp.planner.bench.task import run_task

    _box_mesh(tmp_path / "a$^$.stl")
    hand = tmp_path / "h$_{$.json"
    hand.write_text('{"preset": "three", "name": "t$\\\\q$"}')
    (tmp_path / "s.toml").write_text(
        'samples = 2\ntop = 1\n[settings]\ntable = false\ndirections = "uniform:6"\n'
        '[[objects]]\npath = "a$^$.stl"\nunits = "m"\n[[hands]]\nnames = ["h$_{$.json"]\n'
    )
    suite = load_suite(str(tmp_path / "s.toml"))
    store = ResultStore(str(tmp_path / "res"))
    for task in suite.tasks:
        result = run_task(task.spec)
        assert result["status"] == "ok", result
        store.put(task.key, task.spec, result)
    assert main(["report", str(tmp_path / "res")]) == 0, capsys.readouterr().err
    assert (tmp_path / "res" / "holding_rate.png").read_bytes()[:4] == b"\x89PNG"
    assert "a$^$.stl" in (tmp_path / "res" / "summary.csv").read_text()


@pytest.mark.slow  # a MuJoCo check of three directions: 5 s
def test_validate_plot_draws_a_name_with_dollars_as_text(tmp_path, capsys):
    pytest.importorskip("mujoco", reason="the 'physics' extra")
    spec = tmp_path / "v$^$.json"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    shutil.copy(os.path.join(root, "examples", "square_fig1a.json"), spec)
    plot = tmp_path / "v.png"
    args = ["validate", str(spec), "--plot", str(plot), "--directions", "uniform:3", "--quiet"]
    assert main(args) == 0, capsys.readouterr().err
    assert plot.read_bytes()[:4] == b"\x89PNG"


# -- 3. --scheduler addresses, checked before any work -------------------------------------------
@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("tcp://", "no host"),
        ("tcp://host:notaport", "port 'notaport' is not a number"),
        ("tcp://host:99999", "port 99999 is outside 1-65535"),
        ("::::", "an IPv6 address needs brackets"),
        ("http://x:1", "scheme 'http' is not one of tcp, tls"),
        ("", "empty address"),
        ("tcp://[::1", "without its closing ']'"),
        ("tcp://host", "no port"),
        ("tcp://[zz]:1", "'zz' is not an IPv6 address"),
        ("tcp://999.1.1.1:80", "not an IPv4 address"),
        ("tcp://a_b:80", "not a host name"),
        ("tcp://h:1/x", "only HOST:PORT"),
        ("TCP://127.0.0.1:1", "scheme 'TCP'"),
        ("tcp://h:\u0663", "is not a number"),  # an Arabic-Indic digit: isdigit() but no port
    ],
)
def test_malformed_scheduler_addresses_are_one_line_errors(tmp_path, capsys, address, message):
    out = tmp_path / "out"
    suite = tmp_path / "missing.toml"  # not read: the address is refused first
    assert main(["bench", str(suite), "--out", str(out), "--scheduler", address]) == 2
    _one_line_error(capsys.readouterr().err, f"--scheduler {address!r}: ", message)
    assert not out.exists()


@pytest.mark.parametrize(
    "address",
    ["tcp://10.0.0.5:8786", "tls://[::1]:8786", "localhost:8786", "tcp://my-host.example.org:1"],
)
def test_well_formed_scheduler_addresses_pass(address):
    from cagegrasp.planner.bench.run import check_scheduler

    assert check_scheduler(address) == address


# -- 4. numbers in suites: nan, inf, huge ------------------------------------------------------
_OBJECTS = "[[objects]]\nnames = ['box']\n[[hands]]\nnames = ['three']\n"


def _mesh_entry(option: str) -> str:
    return f"[[objects]]\npath = 'm.stl'\n{option}\n[[hands]]\nnames = ['three']\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[settings]\nfriction = nan\n" + _OBJECTS, "settings.friction: expected a number 0-10"),
        ("[settings]\nfriction = inf\n" + _OBJECTS, "settings.friction: expected a number"),
        ("[settings]\nfriction = -inf\n" + _OBJECTS, "got -inf"),
        ("[settings]\nfriction = 1e308\n" + _OBJECTS, "settings.friction"),
        ("[settings]\nescape_time = inf\n" + _OBJECTS, "settings.escape_time: expected a number"),
        ("[settings]\nescape_time = nan\n" + _OBJECTS, "settings.escape_time"),
        ("[settings]\nescape_runs = " + "9" * 30 + "\n" + _OBJECTS, "settings.escape_runs"),
        ("[settings]\ntable = 1\n" + _OBJECTS, "settings.table: expected true or false"),
        ("time_limit = 100000000000000000\n" + _OBJECTS, "time_limit: expected an integer 1-"),
        ("samples = 100000000000000000\n" + _OBJECTS, "samples: expected an integer 1-100000"),
        ("top = " + "9" * 400 + "\n" + _OBJECTS, "top: expected an integer 1-100000, got 999"),
        ("seeds = [" + "9" * 30 + "]\n" + _OBJECTS, "seeds: expected a list of integers"),
        ("seeds = [1" + "0" * 5000 + "]\n" + _OBJECTS, "not valid TOML: an integer of too many"),
        ("a = " + "[" * 5000 + "\n" + _OBJECTS, "not valid TOML: nested too deeply"),
        (_mesh_entry("mass = nan"), "mass"),
        (_mesh_entry("mass = inf"), "objects[0]: mass"),
        (_mesh_entry("density = -inf"), "density"),
        (_mesh_entry("scale = nan"), "scale"),
        (_mesh_entry("scale = [1, inf, 1]"), "scale"),
        (_mesh_entry("units = ['m']"), "units"),
        (_mesh_entry("body = " + "9" * 30), "objects[0]: body: expected an integer"),
    ],
)
def test_suite_numbers_are_one_line_errors_naming_the_key(tmp_path, capsys, text, message):
    (tmp_path / "m.stl").write_text("")
    suite = tmp_path / "s.toml"
    suite.write_text(text)
    out = tmp_path / "out"
    assert main(["bench", str(suite), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    _one_line_error(err, f"{suite}: ", message)
    assert len(err) < 300 and not out.exists()


def test_suite_limits_are_plans():
    from cagegrasp.planner import planning
    from cagegrasp.planner.bench import suite

    assert suite.MAX_SAMPLES == planning.MAX_SAMPLES


# -- 5. pkg: paths, and system folders as meshes ------------------------------------------------
@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("pkg:", "expected a top-level package name, got ''"),
        ("pkg:/x", "expected a top-level package name, got ''"),
        ("pkg:../x", "expected a top-level package name, got '..'"),
        ("pkg:nonexistent_pkg_27/x", "package 'nonexistent_pkg_27' is not installed"),
        ("pkg:os/x", "'os' is a module, not a package"),
        ("pkg:a.b/x", "expected a top-level package name, got 'a.b'"),
        ("pkg:cagegrasp", "no file named inside the package"),
        ("pkg:cagegrasp/", "no file named inside the package"),
        ("pkg:cagegrasp/../../etc/passwd", "must stay inside the package"),
        ("pkg:cagegrasp//etc/passwd", "must stay inside the package"),
    ],
)
def test_pkg_path_edge_cases_are_one_line_errors(tmp_path, capsys, path, message):
    suite = tmp_path / "s.toml"
    suite.write_text(f"[[objects]]\npath = '{path}'\n[[hands]]\nnames = ['three']\n")
    assert main(["bench", str(suite), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, f"{suite}: objects[0]: {path}: ", message)


def _special(tmp_path, kind: str) -> str:
    """A path of the given kind for a mesh entry (made in ``tmp_path`` where needed)."""
    if kind == "link-dev":
        os.symlink("/dev/zero", tmp_path / "z.stl")
        return str(tmp_path / "z.stl")
    if kind == "link-proc":
        os.symlink("/proc/self/status", tmp_path / "p.stl")
        return str(tmp_path / "p.stl")
    if kind == "fifo":
        os.mkfifo(tmp_path / "f.stl")
        return str(tmp_path / "f.stl")
    if kind == "directory":
        os.mkdir(tmp_path / "d.stl")
        return str(tmp_path / "d.stl")
    return kind


SPECIAL = [
    ("glob", "/proc/*/status", "in /proc, a system folder"),
    ("glob", "/sys/kernel/*", "in /sys, a system folder"),
    ("glob", "/dev/*", "in /dev, a system folder"),
    ("path", "/dev/zero", "is a device"),
    ("path", "/proc/self/status", "in /proc (through a link"),
    ("path", "link-dev", "is a device (/dev/zero), not a regular file"),
    ("path", "link-proc", "in /proc (through a link"),
    ("path", "fifo", "is a named pipe, not a regular file"),
    ("path", "directory", "a directory"),
]


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="Linux's /proc")
@pytest.mark.parametrize(("key", "kind", "message"), SPECIAL)
def test_system_folders_are_not_meshes_in_a_suite(tmp_path, capsys, key, kind, message):
    path = _special(tmp_path, kind)
    suite = tmp_path / "s.toml"
    suite.write_text(f"[[objects]]\n{key} = '{path}'\n[[hands]]\nnames = ['three']\n")
    assert main(["bench", str(suite), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, f"{suite}: objects[0]: ", message)


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="Linux's /proc")
@pytest.mark.parametrize(
    ("kind", "message"), [(k, m) for key, k, m in SPECIAL if key == "path" and "/" not in k]
)
def test_system_folders_are_not_meshes_to_plan(tmp_path, capsys, kind, message):
    path = _special(tmp_path, kind)
    assert main(["plan", path, "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, f"{path}: ", message)


@pytest.mark.skipif(not os.access("/proc/kmsg", os.R_OK), reason="reads /proc/kmsg")
def test_a_link_to_a_file_that_blocks_is_refused_before_it_is_read(tmp_path):
    import subprocess
    import sys

    os.symlink("/proc/kmsg", tmp_path / "k.stl")  # reading it waits for kernel messages
    suite = tmp_path / "s.toml"
    suite.write_text("[[objects]]\npath = 'k.stl'\n[[hands]]\nnames = ['three']\n")
    cmd = [sys.executable, "-m", "cagegrasp", "bench", str(suite), "--out", str(tmp_path / "o")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    _one_line_error(proc.stderr, "k.stl: in /proc (through a link: /proc/kmsg)")


def test_bench_stores_only_results_that_read_back(results):
    from cagegrasp.planner.bench.run import _checked
    from cagegrasp.planner.bench.store import check_result

    base, suite = results
    task = suite.tasks[1]
    with open(base / "res" / "results" / f"{task.key}.json") as fh:
        good = {k: v for k, v in json.load(fh).items() if k not in ("task", "spec")}
    assert _checked(task, good) is good
    bad = dict(good, counts=dict(good["counts"], holding=good["counts"]["evaluated"] + 1))
    out = _checked(task, bad)
    assert out["status"] == "failed" and out["error_class"] == "BadResult"
    assert "counts.holding" in out["error"]
    check_result({"task": task.key, "spec": task.spec, **out}, "stored")  # reads back
