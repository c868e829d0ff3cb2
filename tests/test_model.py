"""Building blocks: directions, friction cones, scaling, modes, kinematic feasibility."""

import itertools
import math

import numpy as np
import pytest

from cagegrasp import InputError
from cagegrasp.planner.paper import square_case
from cagegrasp.quality import (
    Contact,
    Finger,
    Grasp,
    contact_states,
    covered_up_to,
    disturbance_scaling,
    feasible_modes,
    friction_edges,
    is_feasible_literal,
    mode_string,
    paper_directions,
    parse_directions,
    random_grasp,
    robustness,
    uniform_directions,
)
from cagegrasp.quality.kinematics import all_modes
from cagegrasp.quality.modes import parse_mode


def test_paper_directions_order():
    d2 = paper_directions(2)
    assert d2.shape == (14, 3)
    assert d2[:6].tolist() == [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    corners = np.array(list(itertools.product((1, -1), repeat=3))) / np.sqrt(3)
    np.testing.assert_allclose(d2[6:], corners)
    d3 = paper_directions(3)
    assert d3.shape == (76, 6)
    np.testing.assert_allclose(np.linalg.norm(d3, axis=1), 1.0)
    assert d3[11].tolist() == [0, 0, 0, 0, 0, -1]


def test_uniform_directions_seeded():
    a = uniform_directions(50, 3, seed=4)
    np.testing.assert_allclose(a, uniform_directions(50, 3, seed=4))
    assert not np.allclose(a, uniform_directions(50, 3, seed=5))
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    f = uniform_directions(100, 2)
    assert abs(f.mean(axis=0)).max() < 0.05
    assert parse_directions("uniform:7:1", 3).shape == (7, 6)


def test_friction_edges():
    n = np.array([[0.0, 1.0]])
    t = np.array([[[1.0, 0.0]]])
    c = friction_edges(n, t, 0.3, 2)
    np.testing.assert_allclose(c[0], np.array([[0.3, 1.0], [-0.3, 1.0]]) / np.hypot(1, 0.3))
    n3 = np.array([[0.0, 0.0, 1.0]])
    t3 = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    c3 = friction_edges(n3, t3, 0.5, 4)
    np.testing.assert_allclose(np.linalg.norm(c3, axis=-1), 1.0)
    np.testing.assert_allclose(c3[0, 1], np.array([0, 0.5, 1]) / np.hypot(1, 0.5), atol=1e-12)


def test_scaling_symmetric_root():
    inertia = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.2], [0.0, 0.2, 1.5]])
    s = disturbance_scaling(2.0, inertia, 3)
    root = s[3:, 3:]
    np.testing.assert_allclose(root, root.T)
    np.testing.assert_allclose(root @ root, inertia / 2.0, atol=1e-12)
    diag = disturbance_scaling(1.0, np.diag([4.0, 9.0, 1.0]), 3)
    np.testing.assert_allclose(np.diag(diag)[3:], [2.0, 3.0, 1.0])  # = Cholesky when diagonal
    np.testing.assert_allclose(disturbance_scaling(1.0, 2 / 3, 2), np.diag([1, 1, np.sqrt(2 / 3)]))


def test_states_and_strings():
    assert len(contact_states(2)) == 3 and len(contact_states(3)) == 9
    assert mode_string([0, 1, 2], 2) == ". + -"
    assert parse_mode(". +0 --", 3).tolist() == [0, 3, 5]
    assert mode_string(parse_mode(". +0 --", 3), 3) == ". +0 --"


def test_feasible_modes_search_equals_literal():
    """The pruned search finds exactly the modes eq. 9 accepts when listed one by one."""
    for key in ("fig1a", "fig2e"):
        g = square_case(key).grasp
        found = {tuple(m) for m in feasible_modes(g).tolist()}
        literal = {tuple(m) for m in all_modes(g).tolist() if is_feasible_literal(g, m)}
        assert found == literal


def test_position_controlled_fingers_block():
    """Fig. 2(e) with position-controlled fingers is blocked in every direction (section
    4.1.1: the robustness diverges)."""
    g = square_case("fig2e").grasp
    rigid = Grasp(
        [Finger.prismatic(f.contacts, joint=f.jacobians[0, :, 0], tau_max=None) for f in g.fingers],
        g.mass,
        g.inertia,
        g.known_wrench,
        g.friction,
    )
    r = robustness(rigid)
    assert r.holds and r.blocked.all() and r.min == float("inf")
    assert r.to_dict()["min"] is None and r.to_dict()["all_blocked"] is True
    assert r.weakest is None


def test_single_contact_cannot_hold_against_torque():
    f = Finger.prismatic([Contact([0.5, -1.0], [0, 1])], joint=[0, 1], tau_max=40)
    g = Grasp([f], 1.0, 0.5, [0, -9.8, 0], 0.5)
    r = robustness(g)
    assert not r.holds and r.min is None


def test_covered_up_to():
    assert covered_up_to([(0.0, 2.0), (1.5, 4.0)]) == 4.0
    assert covered_up_to([(0.0, 2.0), (2.5, 4.0)]) == 2.0
    assert covered_up_to([(1.0, 2.0)]) == float("-inf")
    assert covered_up_to([(0.0, float("inf"))]) == float("inf")


def test_bad_grasp_inputs():
    with pytest.raises(InputError, match="contact normal: zero vector"):
        Contact([0, 0], [0, 0])
    with pytest.raises(InputError, match="mass must be finite and > 0"):
        Grasp([Finger.prismatic([Contact([0, -1], [0, 1])], [0, 1], 1)], -1, 1, [0, 0, 0], 0.3)
    with pytest.raises(InputError, match="method must be one of"):
        robustness(square_case("fig1a").grasp, method="magic")


@pytest.mark.parametrize("seed", range(4))
def test_kinematic_queries_reuse_witnesses_and_stay_exact(seed):
    """Random row conditions on a random 3D grasp (the kinds the search asks: normal rows
    zero or free, tangent rows free, closed or strict half-lines): a model that answers from
    earlier witnesses decides each like one that solves every query, with fewer LPs, and each
    witness it returns meets the conditions."""
    import cagegrasp.quality.kinematics as kin

    rng = np.random.default_rng(seed)
    grasp = random_grasp(rng, 3, 3)
    reusing = kin.KinematicModel(grasp)
    solving = kin.KinematicModel(grasp)
    solving.max_witnesses = 0
    tangent_codes = [kin.ROW_FREE, kin.ROW_GE0, kin.ROW_LE0, kin.ROW_GE1, kin.ROW_LE1]
    for _ in range(200):
        codes = np.zeros((3, 3), dtype=np.int8)
        codes[:, 0] = rng.choice([kin.ROW_FREE, kin.ROW_ZERO], size=3)
        codes[:, 1:] = rng.choice(tangent_codes, size=(3, 2), p=[0.4, 0.2, 0.2, 0.1, 0.1])
        x = reusing.witness(codes)
        assert (x is None) == (solving.witness(codes) is None)
        if x is not None:
            v = reusing.velocities(x).reshape(-1)
            lo, hi = kin._ROW_LO[codes.reshape(-1)], kin._ROW_HI[codes.reshape(-1)]
            assert np.all(v >= lo - 1e-9) and np.all(v <= hi + 1e-9)
    assert reusing.lp_count < solving.lp_count


def test_kinematic_queries_reuse_certificates_and_stay_exact():
    """Infeasible row conditions refuted by an earlier query's dual ray: a model that keeps
    them decides every query like one that solves each (no witnesses, no certificates), and
    some queries are refuted without an LP (random 3D grasps with 5 contacts)."""
    import cagegrasp.quality.kinematics as kin

    tangent_codes = [kin.ROW_FREE, kin.ROW_ZERO, kin.ROW_GE0, kin.ROW_LE0, kin.ROW_GE1, kin.ROW_LE1]
    refuted = infeasible = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        grasp = random_grasp(rng, 3, 5)
        reusing = kin.KinematicModel(grasp)
        reusing.max_witnesses = 0  # every answer is an LP or a certificate
        solving = kin.KinematicModel(grasp)
        solving.max_witnesses = solving.max_certificates = 0
        for _ in range(300):
            codes = np.zeros((5, 3), dtype=np.int8)
            codes[:, 0] = rng.choice([kin.ROW_FREE, kin.ROW_ZERO], size=5, p=[0.3, 0.7])
            codes[:, 1:] = rng.choice(
                tangent_codes, size=(5, 2), p=[0.2, 0.1, 0.1, 0.1, 0.25, 0.25]
            )
            feasible = solving.witness(codes) is not None
            assert (reusing.witness(codes) is not None) == feasible
            infeasible += not feasible
        assert reusing.lp_count + reusing.refuted == solving.lp_count
        refuted += reusing.refuted
    assert infeasible > 100
    assert refuted > 20


def test_reused_highs_instances_give_the_same_answers(monkeypatch):
    """HiGHS instances go back to a pool after each evaluation and serve the next: the
    answers (values, modes, counts) are those of fresh instances, in any order (the
    ``highs`` backend: the compiled one keeps no pool)."""
    import cagegrasp.quality.lp as lp

    monkeypatch.setenv("CAGEGRASP_LP", "highs")

    rng = np.random.default_rng(7)
    grasps = [random_grasp(rng, 3, 3) for _ in range(4)] + [square_case("fig2a").grasp]

    def answers(order):
        out = {}
        for k in order:
            r = robustness(grasps[k], "paper")
            out[k] = (r.to_dict()["profile"], r.stats.lp_force, r.stats.lp_kinematic)
        return out

    pooled = answers(range(len(grasps)))
    assert lp._FREE  # instances came back
    backwards = answers(reversed(range(len(grasps))))
    monkeypatch.setattr(lp, "_FREE_MAX", 0)
    monkeypatch.setattr(lp, "_FREE", [])
    fresh = answers(range(len(grasps)))
    assert pooled == fresh == backwards


def _literal_cut_bound(rows, zmins, q, tau, nt, column, codes):
    """The cut bound of :mod:`cagegrasp.quality.cuts`, written out: every cut whose reduced
    costs are dual feasible and whose tangential duals' signs the codes allow."""
    from cagegrasp.quality import tolerances as tol
    from cagegrasp.quality.modes import code_bounds

    lo, hi = code_bounds(codes)
    nw, nb = len(q), len(tau)
    best = math.inf
    for y, zmin in zip(rows, zmins, strict=True):
        scale = max(1.0, np.abs(y).max())
        if zmin < -1e-9 * scale:
            continue
        y_tan = y[nw + nb :]
        tiny = 1e-12 * scale
        if np.any((y_tan > tiny) & ~np.isfinite(lo)) or np.any((y_tan < -tiny) & ~np.isfinite(hi)):
            continue
        ys = y[:nw] @ column
        if ys < -tol.CUT_MIN_COSINE * np.linalg.norm(y[:nw]) * np.linalg.norm(column):
            b = -(y[:nw] @ q) + np.minimum(y[nw : nw + nb], 0.0) @ tau
            best = min(best, b / ys)
    return best


@pytest.mark.parametrize("nt", [6, 34])
def test_cut_store_equals_its_literal_bound(nt):
    """The cut store (the duals taken in at the next bound, the older half dropped when
    full; the signs as int64 bits, or as Python integers past 31 tangential rows) gives the
    bound of the literal formula over the cuts it keeps."""
    from cagegrasp.quality.cuts import WrenchCuts
    from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO

    rng = np.random.default_rng(3)
    nw, nb, r = 6, 2, 12
    q, tau = rng.normal(size=nw), rng.uniform(5, 20, size=nb)
    store = WrenchCuts(q, tau, nt, capacity=16)
    rows, zmins = [], []
    for batch in (1, 2, 5, 1, 9, 3, 1, 7):
        for _ in range(batch):
            y = rng.normal(size=nw + nb + nt) * rng.choice([0.0, 1e-14, 1.0], size=nw + nb + nt)
            z = np.abs(rng.normal(size=r)) - rng.choice([0.0, 1e-3], p=[0.9, 0.1])
            store.add(y.tolist(), z.tolist())
            rows.append(y)
            zmins.append(z.min())
        for _ in range(5):
            codes = rng.choice([ZERO, PLUS, MINUS, FREE], size=nt).astype(np.int8)
            column = rng.normal(size=nw)
            got = store.bound(column, store.forbidden(codes))
            # the store keeps at most 16: the newest since its last drop of the older half
            kept = len(store)
            valid = [i for i in range(len(rows)) if zmins[i] >= -1e-9 * max(1, abs(rows[i]).max())]
            keep = valid[len(valid) - kept :]
            want = _literal_cut_bound(
                [rows[i] for i in keep], [zmins[i] for i in keep], q, tau, nt, column, codes
            )
            assert got == pytest.approx(want, rel=1e-12) or got == want == math.inf
    for taken_in in (1, 3):  # each cut alone, kept once or three times
        for _ in range(20):
            y = rng.normal(size=nw + nb + nt)
            y[nw + nb :] *= rng.choice([0.0, 1.0], size=nt)
            column = -np.sign(y[:nw]) * rng.uniform(0.1, 1.0, size=nw)  # y_eq . s < 0
            alone = WrenchCuts(q, tau, nt)
            for _ in range(taken_in):
                alone.add(y.tolist(), [0.0] * r)
            codes = np.full(nt, ZERO, dtype=np.int8)
            want = _literal_cut_bound([y], [0.0], q, tau, nt, column, codes)
            assert want < math.inf
            assert alone.bound(column, alone.forbidden(codes)) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_force_lp_cuts_bound_every_mode_and_are_tight_at_their_own_direction(seed):
    """The duals of optimal force LPs, kept as cuts, bound the optimum of every mode they
    apply to in every direction (checked by solving each), and at an LP's own direction and
    codes the bound is that LP's optimum (3D grasps with joint limits and gravity)."""
    from cagegrasp.quality.forces import ForceModel
    from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO

    rng = np.random.default_rng(seed)
    grasp = random_grasp(rng, 3, 3)
    while not robustness(grasp, "uniform:4").holds:
        grasp = random_grasp(rng, 3, 3)
    dirs = parse_directions("paper", 3)
    model = ForceModel(grasp)
    check = ForceModel(grasp)
    nt = grasp.num_contacts * 2
    cap = 1e6
    for model_ in (model, check):
        model_.set_zeta_bounds(0.0, cap)
    assert not model.cuts.keeping  # until a search first bounds a node with them
    model.cuts.keeping = True
    own = []
    for _ in range(24):
        codes = rng.choice([ZERO, PLUS, MINUS, FREE], size=nt, p=[0.05, 0.1, 0.1, 0.75])
        codes = codes.astype(np.int8)
        model.set_direction(dirs[rng.integers(len(dirs))])
        model.set_codes(codes)
        res = model.solve(keep_cut=True)
        if res.status == "optimal" and res.value < cap * 0.5:
            own.append((model._direction.copy(), codes, res.value))
    assert len(own) > 5
    cuts = model.cuts
    for column, codes, value in own:  # tight at its own LP
        assert cuts.bound(column, cuts.forbidden(codes)) == pytest.approx(value, rel=1e-7)
    bounded = 0
    for _ in range(100):
        codes = rng.choice([ZERO, PLUS, MINUS, FREE], size=nt, p=[0.1, 0.25, 0.25, 0.4])
        codes = codes.astype(np.int8)
        direction = dirs[rng.integers(len(dirs))]
        check.set_direction(direction)
        check.set_codes(codes)
        res = check.solve()
        bound = cuts.bound(check._direction, cuts.forbidden(codes))
        if res.status == "optimal":
            assert res.value <= bound * (1 + 1e-7) + 1e-7
            bounded += bound < math.inf
        else:
            assert res.status == "infeasible"
    assert bounded > 10


def test_search_with_cuts_gives_the_answers_of_the_search_without(monkeypatch):
    """The cuts only order and prune the search's nodes: the profile (values and covered
    reach) is the one without them, with fewer force LPs over the set (random 3D grasps of 3
    and 4 contacts, a square case of the paper)."""
    import cagegrasp.quality.search as search_module

    rng = np.random.default_rng(11)
    grasps = []
    while len(grasps) < 5:
        g = random_grasp(rng, 3, 3 + len(grasps) // 4)
        if robustness(g, "uniform:4").holds:
            grasps.append(g)
    grasps += [square_case("fig2a").grasp, square_case("fig2e").grasp]

    def profiles():
        out, lps, cut = [], 0, 0
        for g in grasps:
            r = robustness(g, "paper")
            out.append([(p.value, p.covered_to) for p in r.profile])
            lps += r.stats.lp_force
            cut += r.stats.to_dict()["counts"]["search_nodes_cut"]
        return out, lps, cut

    with_cuts, lps_with, cut_with = profiles()
    monkeypatch.setattr(search_module, "USE_CUTS", False)
    without, lps_without, cut_without = profiles()
    assert cut_with > 0 and cut_without == 0
    for a, b in zip(with_cuts, without, strict=True):
        for (va, ca), (vb, cb) in zip(a, b, strict=True):
            assert va == pytest.approx(vb, rel=1e-9, abs=1e-9)
            assert ca == pytest.approx(cb, rel=1e-9, abs=1e-9)
    assert lps_with < lps_without


def _hand_made_results() -> list:
    """Results whose profiles have what the measure rarely gives: a gap, blocked directions,
    covered_to not the value, zeros of either sign, a value of another float type."""
    from dataclasses import replace

    from cagegrasp.quality.results import direction_results

    base = robustness(square_case("fig1a").grasp)
    dirs = base.directions
    k = len(dirs)
    values = [float(v) for v in base.values]
    values[1] = math.inf
    values[2] = 0.0
    values[3] = -0.0
    values[4] = np.float64(values[4])
    covered = list(values)
    covered[0] = values[0] / 3.0  # a gap
    covered[1] = 12.5  # blocked, covered to a finite value: a gap
    covered[3] = 0.0
    covered[5] = None
    blocked = [v == math.inf for v in values]
    modes = [p.mode for p in base.profile]
    profile = direction_results(dirs, values, blocked, modes, covered)
    return [replace(base, profile=profile), replace(base, profile=(*profile[: k - 1], profile[0]))]


def test_to_json_is_json_dumps_of_to_dict():
    """RobustnessResult.to_json (the profile written from cached pieces, a number written once
    for its value and its covered_to) is json.dumps of the prefix and to_dict, character for
    character, whatever the result."""
    import json

    from cagegrasp.planner.paper import SQUARE_CASES, t_case_3d

    rng = np.random.default_rng(5)
    results = [robustness(square_case(key).grasp) for key in SQUARE_CASES]
    results += [robustness(random_grasp(rng, d, m)) for d, m in ((2, 2), (2, 3), (3, 3))]
    results += [robustness(t_case_3d(True).grasp, stop_below=math.inf)]  # pruned
    results += [robustness(square_case("fig1a").grasp, method="enumerate")]
    results += _hand_made_results()
    assert any(not r.holds for r in results) and any(r.pruned for r in results)
    for r in results:
        for prefix in (None, {"spec": 'a \u00e9 "b"', "name": None}, {"holds": "first"}):
            want = json.dumps({**(prefix or {}), **r.to_dict()}, allow_nan=False)
            assert r.to_json(prefix) == want


def test_new_stats_refuses_a_field_solve_stats_does_not_have():
    from cagegrasp.quality.results import SolveStats, new_stats

    assert new_stats(nodes=3) == SolveStats(nodes=3)
    with pytest.raises(TypeError, match="no field 'nodez'"):
        new_stats(nodez=3)
