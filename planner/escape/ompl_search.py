"""The escape search, worker side: OMPL 2.x planning in SE(2)/SE(3) with FCL validity.

The object moves in SE(2) (planar objects) or SE(3) among the fixed finger bodies of a grasp
(and the scene's support plane).  A state is valid when FCL finds no collision between the
object, placed at that pose, and the finger bodies shrunk by a stated clearance
(:data:`ESCAPE_CLEARANCE_FRACTION` of the object's size: at the grasp pose the fingers touch
the object, and the shrink makes that start valid without ignoring collisions).  The goal is
the object's COM farther than a radius from the cage: beyond it the object cannot touch any
finger.  Each run first tries deterministic probes, then one planner call with a time limit.

With gravity, the escape energy is the least rise of potential energy along an escape path:
the validity checker also rejects states whose potential energy exceeds the start's by more
than a bound, and a bisection on that bound ends on a bracket ``[lo, hi]``: an escape was found
with ``hi``, none with ``lo``.  A search that finds nothing within its budget is evidence,
not proof: the result says "no escape found in N runs of T s", never "caged".

Facts about the OMPL 2.x bindings this relies on: states come from ``space.allocState()``;
validity checkers are plain Python callables; ``si.isValid`` does not check bounds;
RRTConnect and BIT* need a sampleable goal; ``ompl.util.RNG.setSeed`` only works before any
planner or sampler exists (the worker sets it first).
"""

from __future__ import annotations

import itertools
import math
import signal
import statistics
import time

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.objects.transforms import matrix_from_quaternion
from cagegrasp.planner.escape.search import ENERGY_STEPS

__all__ = ["ESCAPE_CLEARANCE_FRACTION", "GOAL_SAMPLES", "OmplEscape", "run_search"]

#: Shrink of the finger bodies for the escape search, as a fraction of the object's size.
#: Larger than the planner's contact clearance: the planners need room to leave the start.
ESCAPE_CLEARANCE_FRACTION = 0.01

#: Goal states a planner may draw from the goal region (``maxSampleCount``).  BIT* adds every
#: goal sample to its graph before it plans (and would never stop at 2^30); RRTConnect grows a
#: tree from each.  64 points spread over the goal sphere are plenty for either.
GOAL_SAMPLES = 64


def run_search(problem, runs, time_limit, seed, planner, energy, run_limit_s) -> dict:
    """The whole search of one job (the JSON form of
    :class:`~cagegrasp.planner.escape.search.EscapeResult`)."""
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # OMPL refuses 0; before any sampler exists
    search = OmplEscape(problem, seed, run_limit_s)
    found = [search.solve(planner, time_limit, math.inf) for _ in range(runs)]
    ok = [f for f in found if f is not None]
    best = min(ok, key=lambda f: f["length"]) if ok else None
    result = {
        "escaped": bool(ok),
        "runs": runs,
        "successes": len(ok),
        "time_limit_s": time_limit,
        "planner": planner,
        "seed": seed,
        "success_rate": len(ok) / runs,
        "median_time_s": statistics.median(f["time"] for f in ok) if ok else None,
        "path": best["poses"] if best else None,
        "min_clearance": best["clearance"] if best else None,
        "energy": None,
        "energy_bracket": None,
        "goal_radius_m": search.goal_radius,
        "clearance_m": search.clearance,
        "verdict": (
            f"escape found in {len(ok)} of {runs} runs"
            if ok
            else f"no escape found in {runs} runs of {time_limit:g} s (evidence, not proof)"
        ),
    }
    if energy and best is not None and search.weight > 0:
        lo, hi = 0.0, max(best["rise"], 0.0)
        tries = max(1, runs // 2)
        small = 1e-3 * search.weight * search.size

        def attempt(bound):
            for _ in range(tries):
                f = search.solve(planner, time_limit, bound)
                if f is not None:
                    return f
            return None

        f = None if hi > small else best
        if f is None:
            f = attempt(small)
        if f is not None:
            hi = min(hi, max(f["rise"], 0.0)) + 0.0  # + 0.0 turns -0.0 into 0.0
        else:
            lo = small
            for _ in range(ENERGY_STEPS):
                mid = 0.5 * (lo + hi)
                f = attempt(mid)
                if f is not None:
                    hi = min(mid, max(f["rise"], 0.0))
                else:
                    lo = mid
        result["energy"] = hi
        result["energy_bracket"] = [lo, hi]
    return result


class OmplEscape:
    """State space, validity checker and goal of one grasp (worker process only).

    Parameters
    ----------
    problem : cagegrasp.planner.escape.EscapeProblem
    seed : int
        Seed of the goal sampling.
    run_limit_s : float
        Hard limit of one :meth:`solve`, s (``SIGALRM`` ends the process beyond it).
    """

    def __init__(self, problem, seed: int, run_limit_s: float = math.inf):
        import fcl

        from cagegrasp.planner.hands import CollisionChecker

        self.fcl = fcl
        self.run_limit_s = run_limit_s
        obj, hand, cand = problem.obj, problem.hand, problem.candidate
        self.size = obj.size
        self.clearance = ESCAPE_CLEARANCE_FRACTION * obj.size
        checker = CollisionChecker(obj, hand, clearance=self.clearance)
        self.parts = checker.bodies(cand)
        # The table is tested exactly and analytically: the lowest point of a polyhedron is a
        # vertex of its convex hull.  (FCL's distance between a BVH and a Halfspace crashes
        # the process, python-fcl 0.7.)
        self.table = problem.scene.table
        self.hull = np.asarray(obj.mesh.convex_hull.vertices, dtype=float)
        mesh = obj.mesh
        self.object = checker.scene.object  # moved to each state's pose by the validity checker
        self.dimension = obj.dimension
        g = np.asarray(problem.gravity, dtype=float)
        self.gravity = np.append(g, 0.0) if g.shape == (2,) else g
        self.mass = float(obj.mass)
        self.weight = self.mass * float(np.linalg.norm(self.gravity))
        reach = checker.reach(cand)
        circum = float(np.max(np.linalg.norm(mesh.vertices, axis=1)))
        self.goal_radius = reach + circum + 0.05 * obj.size
        self.rng = np.random.default_rng(seed)
        self.min_feature = max(checker.thinnest(), 1e-4)
        self.circum = circum
        self._build()

    # pose helpers
    def _pose(self, state):
        if self.dimension == 2:
            c, s = math.cos(state.getYaw()), math.sin(state.getYaw())
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            return rot, np.array([state.getX(), state.getY(), 0.0])
        r = state.rotation()
        q = np.array([r.x, r.y, r.z, r.w])
        return matrix_from_quaternion(q), np.array([state.getX(), state.getY(), state.getZ()])

    def _place(self, state):
        """Move the object's FCL model to the state's pose; its rotation and translation."""
        rot, t = self._pose(state)
        self.object.setTransform(self.fcl.Transform(rot, t))
        return rot, t

    def plane_gap(self, rot, t) -> float:
        """Height of the object's lowest point above the table, m (inf: none)."""
        if self.table is None:
            return math.inf
        n = self.table.normal
        return float(np.min(self.hull @ (rot.T @ n)) + t @ n - self.table.height)

    def potential(self, t) -> float:
        """Potential energy relative to the start, J."""
        return -self.mass * float(self.gravity @ t)

    def _build(self):
        from ompl import base as ob

        b = 1.5 * self.goal_radius
        if self.dimension == 2:
            space = ob.SE2StateSpace()
            bounds = ob.RealVectorBounds(2)
        else:
            space = ob.SE3StateSpace()
            bounds = ob.RealVectorBounds(3)
        bounds.setLow(-b)
        bounds.setHigh(b)
        space.setBounds(bounds)
        self.space = space
        self.bound = math.inf
        si = ob.SpaceInformation(space)

        def valid(state) -> bool:
            rot, t = self._place(state)
            if self.potential(t) > self.bound or self.plane_gap(rot, t) < 0:
                return False
            req = self.fcl.CollisionRequest()
            for part in self.parts:
                if self.fcl.collide(self.object, part, req, self.fcl.CollisionResult()) > 0:
                    return False
            return True

        si.setStateValidityChecker(valid)
        # a motion is checked at steps that move no object point by more than half the
        # thinnest finger feature (a rotation moves points by up to the circumradius per rad)
        scale = max(1.0, self.circum)
        si.setStateValidityCheckingResolution(
            min(0.01, 0.5 * self.min_feature / scale / space.getMaximumExtent())
        )
        si.setup()
        self.si = si
        self.valid = valid
        problem = self

        class Goal(ob.GoalSampleableRegion):
            def __init__(self, si_):
                super().__init__(si_)
                self.setThreshold(1e-9)

            def distanceGoal(self, state) -> float:
                t = problem._pose(state)[1]
                return max(0.0, problem.goal_radius - float(np.linalg.norm(t)))

            def sampleGoal(self, state) -> None:
                problem._sample_goal(state)

            def maxSampleCount(self) -> int:
                return GOAL_SAMPLES

            def couldSample(self) -> bool:
                return True

        self.goal_class = Goal

    def _sample_goal(self, state):
        d = self.dimension
        for _ in range(32):
            v = self.rng.standard_normal(d)
            pos = 1.05 * self.goal_radius * v / np.linalg.norm(v)
            p3 = np.append(pos, 0.0) if d == 2 else pos
            if self.potential(p3) <= self.bound:
                break
        if d == 2:
            state.setX(float(pos[0]))
            state.setY(float(pos[1]))
            state.setYaw(float(self.rng.uniform(-math.pi, math.pi)))
        else:
            state.setXYZ(float(pos[0]), float(pos[1]), float(pos[2]))
            q = self.rng.standard_normal(4)
            q /= np.linalg.norm(q)
            r = state.rotation()
            r.w, r.x, r.y, r.z = (float(x) for x in q)

    def _state(self, t: np.ndarray):
        st = self.space.allocState()
        if self.dimension == 2:
            st.setX(float(t[0]))
            st.setY(float(t[1]))
            st.setYaw(0.0)
        else:
            st.setXYZ(float(t[0]), float(t[1]), float(t[2]))
            st.rotation().setIdentity()
        return st

    def probe_paths(self):
        """Deterministic candidate escapes tried before sampling: straight translations in
        16 (planar) or 26 directions, and, under gravity, lift-then-slide motions (up as far
        as the energy bound allows, then horizontally out).  Each is a list of waypoints."""
        d = self.dimension
        if d == 2:
            ang = np.arange(16) * (2 * math.pi / 16)
            dirs = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(16)])
        else:
            grid = np.array([v for v in np.ndindex(3, 3, 3) if v != (1, 1, 1)], dtype=float) - 1
            dirs = grid / np.linalg.norm(grid, axis=1, keepdims=True)
        far = 1.05 * self.goal_radius
        paths = [[np.zeros(3), far * u] for u in dirs]
        if self.weight > 0:
            up = -self.gravity / np.linalg.norm(self.gravity)
            lift = self.bound / self.weight if math.isfinite(self.bound) else self.goal_radius
            lift = min(lift, self.goal_radius) * (1 - 1e-9)
            side = dirs - (dirs @ up)[:, None] * up
            norms = np.linalg.norm(side, axis=1)
            for u, nrm in zip(side, norms, strict=True):
                if nrm > 1e-9:
                    top = lift * up
                    paths.append([np.zeros(3), top, top + far * u / nrm])
        return paths

    def _probe(self):
        for waypoints in self.probe_paths():
            states = [self._state(w) for w in waypoints]
            if all(self.si.checkMotion(a, b) for a, b in itertools.pairwise(states)):
                end = waypoints[-1]
                if np.linalg.norm(end) >= self.goal_radius and self.potential(end) <= self.bound:
                    return waypoints
        return None

    def solve(self, planner: str, time_limit: float, bound: float):
        """One escape attempt under the hard per-run limit: the escape path found (dict) or
        ``None``."""
        if math.isfinite(self.run_limit_s):
            signal.setitimer(signal.ITIMER_REAL, self.run_limit_s)
        try:
            return self._solve(planner, time_limit, bound)
        finally:
            if math.isfinite(self.run_limit_s):
                signal.setitimer(signal.ITIMER_REAL, 0.0)

    def _solve(self, planner: str, time_limit: float, bound: float):
        """The probes, then one planner call."""
        from ompl import geometric as og

        self.bound = bound
        t0 = time.perf_counter()
        probe = self._probe()
        if probe is not None:
            return self._describe([self._state(w) for w in probe], time.perf_counter() - t0)
        start = self.space.allocState()
        if self.dimension == 2:
            start.setX(0.0)
            start.setY(0.0)
            start.setYaw(0.0)
        else:
            start.setXYZ(0.0, 0.0, 0.0)
            start.rotation().setIdentity()
        if not self.valid(start):
            raise InputError("the object collides with the fingers at the grasp pose")
        ss = og.SimpleSetup(self.si)
        ss.setStartState(start)
        ss.setGoal(self.goal_class(self.si))
        make = {
            "rrtconnect": og.RRTConnect,
            "rrt": og.RRT,
            "rrtstar": og.RRTstar,
            "bitstar": og.BITstar,
        }[planner]
        ss.setPlanner(make(self.si))
        ss.solve(time_limit)
        if not ss.haveExactSolutionPath():
            return None
        path = ss.getSolutionPath()
        path.interpolate(max(50, path.getStateCount()))
        states = [path.getState(k) for k in range(path.getStateCount())]
        return self._describe(states, time.perf_counter() - t0)

    def _describe(self, states, elapsed: float) -> dict:
        """Length, poses, highest potential and least clearance of a path of states."""
        from ompl import geometric as og

        path = og.PathGeometric(self.si)
        for st in states:
            path.append(st)
        length = path.length()
        path.interpolate(max(50, path.getStateCount()))
        poses, rise, clearance = [], -math.inf, math.inf
        for k in range(path.getStateCount()):
            st = path.getState(k)
            rot, t = self._place(st)
            rise = max(rise, self.potential(t))
            clearance = min(clearance, self.plane_gap(rot, t))
            for part in self.parts:
                res = self.fcl.DistanceResult()
                clearance = min(
                    clearance, self.fcl.distance(self.object, part, self.fcl.DistanceRequest(), res)
                )
            if self.dimension == 2:
                poses.append([st.getX(), st.getY(), st.getYaw()])
            else:
                r = st.rotation()
                poses.append([st.getX(), st.getY(), st.getZ(), r.x, r.y, r.z, r.w])
        return {
            "time": elapsed,
            "length": length,
            "poses": poses,
            "rise": rise,
            "clearance": clearance,
        }
