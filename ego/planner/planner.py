"""OvertakePlanner: the lethargy-QP overtaking planner (planner.md §2, report §2).

plan() builds the corridor and ramps for each candidate order (planner.md §2.6), solves the QP
with one re-linearisation pass (§2.5), extracts a Trajectory (§2.7), verifies it (§2.5 step 6)
and falls back (§4) to the previous plan, an abort manoeuvre or "no plan" (the driver then
follows the leader in ACC). No exception escapes plan().
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from ego.types import EgoState, PlanResult, RoadGeometry, TrafficSnapshot, Trajectory

from .classify import classify
from .config import PlannerConfig
from .corridor import Vehicle, add_ramp, add_stay_behind, build_corridor, leader_zones
from .extract import extract
from .fallback import abort_plan
from .qp import LethargyQP, QPData, Solution
from .solvers import make_backend
from .verify import make_obstacles, verify


@dataclass(slots=True)
class _Last:
    """A solved QP (per solver slot; the accepted one is also self._last): linearisation
    point and warm start of the next replan."""

    t_abs: float
    x0: float
    vL: float
    leader_id: str
    s: np.ndarray
    sol: Solution
    key: tuple
    data: QPData          # the problem it solved (for diagnostics and tests)


@dataclass(slots=True)
class _Candidate:
    name: str             # e.g. "L1/O1/A0": leaders overtaken / oncoming passing first / gap
    data: QPData
    s: np.ndarray
    needs_speed: bool = True   # some order makes the ego go first: may need up to v_max
    platoon: tuple = ()        # ids of the leaders overtaken
    o_first: bool = False      # some oncoming car passes first (a low-speed QP OSQP stalls on)
    sol: Solution | None = None
    traj: Trajectory | None = None


class OvertakePlanner:
    """Protocol-compatible planner: plan(t, ego, traffic, previous) -> PlanResult."""

    def __init__(self, config: PlannerConfig, road: RoadGeometry, ego_length: float,
                 ego_width: float, set_speed: float) -> None:
        self.cfg = config
        self.road = road
        self.lE = float(ego_length)
        self.wE = float(ego_width)
        self.vref = float(set_speed)
        self.v_max = float(config.v_max if config.v_max is not None else set_speed + 2.78)
        assert self.v_max > 0 and self.lE > 0 and self.wE > 0
        self.backend = make_backend(config)
        fb = config.fallback_solver
        self.fallback_backend = make_backend(config, fb) if fb and fb != config.solver else None
        self._qps: dict[tuple, LethargyQP] = {}
        self._last: _Last | None = None
        # per solver slot (QP key, candidate order): last solution, zbar factorised, and the
        # slots OSQP could not solve (they go straight to the fallback solver)
        self._slots: dict[tuple, _Last] = {}
        self._zbar_loaded: dict[tuple, np.ndarray] = {}
        self._hard: set[tuple] = set()
        self._issued: tuple = (None, None)     # last trajectory returned and its horizon end
        self._S_last: dict[int, float] = {}    # s-horizon last used, per platoon size
        self._overtaking: tuple = ()           # leader ids of the last accepted plan

    # ------------------------------------------------------------------ public
    def plan(self, t: float, ego: EgoState, traffic: TrafficSnapshot,
             previous: Trajectory | None) -> PlanResult:
        t_start = time.perf_counter()
        self._timers = {"constraints": 0.0, "qp": 0.0, "extract": 0.0, "verify": 0.0}
        self._iters = 0
        try:
            res = self._plan(float(t), ego, traffic, previous)
        except Exception as exc:                      # noqa: BLE001 - nothing escapes plan()
            res = PlanResult(float(t), "error", False, 0.0, self._iters,
                             reason=f"{type(exc).__name__}: {exc}")
        res.solve_ms = (time.perf_counter() - t_start) * 1e3
        res.iterations = self._iters
        res.extra.update({f"{k}_ms": v * 1e3 for k, v in self._timers.items()})
        return res

    # ------------------------------------------------------------------ steps
    def _plan(self, t, ego, traffic, previous) -> PlanResult:
        cfg, w = self.cfg, self.road.lane_width
        tc = time.perf_counter()
        c, s_ = math.cos(ego.psi), math.sin(ego.psi)
        vx_in = ego.vx * c - ego.vy * s_                  # inertial dX/dt
        vy_in = ego.vx * s_ + ego.vy * c                  # inertial dY/dt
        in_left = ego.y + 0.5 * self.wE > 0.0             # some part of the ego in the left lane
        behind = cfg.detection_range if in_left else 0.0
        cl = classify(ego, traffic, self.road, self.lE, cfg.detection_range, behind)
        dx = cl.dx
        tx = traffic
        # leader candidates: own lane, not yet cleared by the overtaking window (planner.md §2.6)
        # a leader of the accepted plan's platoon stays a leader candidate until its window is
        # cleared, also once the ego is back in its own lane (the return is then planned with
        # the same corridor, not forced by a box that has suddenly lost its window)
        same = list(cl.same_lane)
        if self._overtaking and not in_left:
            ids = {str(v): i for i, v in enumerate(tx.ids)}
            for vid in self._overtaking:
                i = ids.get(vid)
                if (i is not None and i not in same and -w < float(tx.y[i]) < 0.0
                        and math.cos(float(tx.psi[i])) > 0.0):
                    same.append(i)
            same.sort(key=lambda i: dx[i])
        leaders = []
        for i in same:
            dv_i = self.vref - float(tx.vx[i])
            half = 0.5 * (float(tx.length[i]) + self.lE) + cfg.m_lon
            if dx[i] > 0 or dx[i] + half + cfg.tau_rl * max(dv_i, 0.0) > 0:
                leaders.append(int(i))
        obs = make_obstacles(tx, np.concatenate([np.asarray(leaders, int), cl.oncoming, cl.adjacent]))
        ctx = dict(t=t, ego=ego, vx=vx_in, vy=vy_in, in_left=in_left, obs=obs, tx=tx,
                   leaders=leaders, previous=previous, cl=cl)
        self._timers["constraints"] += time.perf_counter() - tc

        if not leaders:
            return self._fallback(ctx, "no_leader", "no leader ahead in the ego lane")
        L0 = leaders[0]
        vL = float(tx.vx[L0])
        dv_ref = self.vref - vL
        if dv_ref < cfg.min_speed_advantage:
            return self._fallback(ctx, "skipped", f"set speed only {dv_ref:.2f} m/s above the "
                                  f"leader (< {cfg.min_speed_advantage})")
        if self.v_max - vL <= cfg.eps_speed:
            return self._fallback(ctx, "infeasible", f"v_max {self.v_max:.2f} m/s not above "
                                  f"leader {vL:.2f} + eps")
        if vx_in < vL + cfg.eps_speed - cfg.v0_clip_tol:
            return self._fallback(ctx, "skipped", f"ego {vx_in:.2f} m/s not faster than the "
                                  f"leader {vL:.2f} m/s + eps")
        cands, screened = self._candidates(ctx, leaders, vL, dv_ref)
        if not cands:
            return self._fallback(ctx, "infeasible", "; ".join(screened) or "no candidate")
        try:
            best, reasons = self._solve_candidates(ctx, cands, vL, str(tx.ids[L0]), screened)
        except _SolverError as exc:
            return self._fallback(ctx, "error", str(exc))
        if best is None:
            return self._fallback(ctx, "infeasible", "; ".join(reasons)[:500])
        # the corridor of the chosen order (report §2.2, Fig. 10) along the planned path, in the
        # road frame: X_k = X_E(0) + s_k + vL t_k (planner.md §2.7), y = Y - w
        w = self.road.lane_width
        corridor = {"x": ego.x + best.s + vL * best.sol.t, "ymin": best.data.ymin - w,
                    "ymax": best.data.ymax - w, "yref": best.data.yref - w}
        return PlanResult(t, "solved", True, 0.0, 0, reason="", trajectory=best.traj,
                          extra={"order": best.name, "N": len(best.s), "obj": best.sol.obj,
                                 "candidates": len(cands), "rejected": reasons,
                                 "corridor": corridor})

    def _candidates(self, ctx, leaders, vL, dv_ref):
        """Candidate orders (planner.md §2.6): leader platoons x oncoming gaps x adjacent gaps."""
        cfg, w, tx, ego, cl = self.cfg, self.road.lane_width, ctx["tx"], ctx["ego"], ctx["cl"]
        tc = time.perf_counter()

        def veh(i):
            x_now = tx.x[i] + tx.vx[i] * (ctx["t"] - tx.t)    # snapshot -> plan time
            return Vehicle(float(x_now - ego.x), float(tx.vx[i]), float(tx.y[i] + w),
                           float(tx.length[i]), float(tx.width[i]))

        Ls = [veh(i) for i in leaders]
        onc = [veh(i) for i in cl.oncoming]      # sorted by distance: O_1 is the nearest
        adj = [veh(i) for i in cl.adjacent]      # sorted by s0: A_1 is the rearmost
        Y0 = ego.y + w
        z0, p0, q0 = self._initial(ctx, vL)
        zref = 1.0 / dv_ref
        S0 = cfg.horizon * dv_ref
        # "O first" for every oncoming car seen: the ego must not rely on the road beyond the
        # detection range being empty; a car just out of range (at the speed limit, or the
        # fastest one seen) goes after the ego (planner.md §4 case 9, prediction limits)
        unseen = None
        if onc and cfg.unseen_oncoming:
            v_u = max(self.road.speed_limit, max(-o.v for o in onc))
            unseen = Vehicle(cfg.detection_range, -v_u, 1.5 * w, max(o.length for o in onc),
                             max(o.width for o in onc))
        out, screened = [], []
        n_ok: dict = {}           # (platoon, adjacent gap) -> oncoming gaps kept
        # platoons: leader 1 alone, or with the next leaders that are within the horizon
        # the next leader joins the platoon only while the windows overlap: with room between
        # them the ego returns to its lane in between (two overtakes, report Fig. 25) instead
        # of staying in lane 2 from the first to the last
        n_platoon = 1
        for L in Ls[1:3]:
            if L.s0 >= S0:
                break
            z_pl = leader_zones(Ls[:n_platoon], vL, dv_ref, self.lE, self.wE, cfg)
            z_nx = leader_zones([L], vL, dv_ref, self.lE, self.wE, cfg)
            if z_nx.win_lo - z_pl.win_hi > cfg.platoon_gap:
                break
            n_platoon += 1
        for j in range(n_platoon):
            zones = leader_zones(Ls[: j + 1], vL, dv_ref, self.lE, self.wE, cfg)
            S_hard = zones.win_hi + 30.0                           # planner.md §4 case 5
            S = max(S0, S_hard)
            S_cap = np.inf
            if j + 1 < len(Ls) and Ls[j + 1].v - vL <= 1e-6:
                # the next leader stays ahead (not overtaken) and does not drift away in s: the
                # grid, which the ego traverses, must end behind it (add_stay_behind)
                nx = Ls[j + 1]
                S_cap = nx.s0 - (0.5 * (nx.length + self.lE) + cfg.m_lon + cfg.tau_f * dv_ref)
                if S_cap < S_hard:
                    screened.append(f"L{j + 1}: no room to return before leader {j + 2}")
                    continue
            # fewer distinct QP sizes: keep the last S while it covers S_hard, is within half a
            # quantum of the nominal T_h*dv_ref and at most a quantum longer than needed
            q_ = cfg.s_quantum
            S_last = self._S_last.get(j)
            if S_last is None or not (S_last >= S_hard and S - 0.5 * q_ <= S_last <= S + q_):
                S_last = self._S_last[j] = q_ * math.ceil(S / q_)
            S = S_last
            if S > S_cap:
                S = max(cfg.s_quantum * math.floor(S_cap / cfg.s_quantum), S_hard)
            N = int(math.ceil(S / cfg.ds - 1e-9)) + 1
            s = np.arange(N) * cfg.ds
            slope = cfg.widen_slope * math.tan(math.radians(cfg.heading_max_deg)) * (1.0 + vL * z0)
            base = build_corridor(s, w, zones, Y0, self.wE, slope, cfg)
            # beside the leader(s) the plan is pulled to the lane-2 centre (yref = 1.5 wl,
            # planner.md §2.6) with w_y_crit: with the authors' w_y alone the smoothness terms
            # win over the short critical zone and the ego only just clears the leader
            wy = np.where(base.crit, cfg.w_y_crit, cfg.w_y)
            if j + 1 < len(Ls):
                add_stay_behind(base, Ls[j + 1], vL, self.lE, dv_ref, cfg)
            for io, ia in itertools.product(range(len(onc) + 1), range(len(adj) + 1)):
                cor = base.with_ramps()
                ok = True
                onc_k = onc
                if io == len(onc) > 0 and unseen is not None:
                    onc_k = onc + [unseen]    # every seen car passes first: the unseen one next
                for k, o in enumerate(onc_k):
                    g0 = 0.5 * (o.length + self.lE)
                    clos = self.vref - o.v                          # closing speed vref + vO
                    if k < io:   # O passes first
                        add_ramp(cor, o, vL, w, self.lE, g0 + cfg.m_lon + cfg.tau_r * clos, False)
                    else:        # ego first
                        L = g0 + cfg.m_lon + cfg.tau_f * clos
                        add_ramp(cor, o, vL, w, self.lE, L, True)
                        ok = ok and self._screen_ego_first(o, base, vL, L, g0, w)
                for k, a in enumerate(adj):
                    g0 = 0.5 * (a.length + self.lE)
                    rel = abs(a.v - self.vref)
                    if k < ia:   # A_k behind the chosen gap: ego ahead of A
                        add_ramp(cor, a, vL, w, self.lE, g0 + cfg.m_lon + cfg.tau_r * rel, False)
                    else:
                        add_ramp(cor, a, vL, w, self.lE, g0 + cfg.m_lon + cfg.tau_f * rel, True)
                cname = f"L{j + 1}/O{io}/A{ia}"
                if not ok:
                    screened.append(f"{cname}: oncoming too close to go first")
                    continue
                # a ramp row at k = 0 has only fixed values (Y_0, t_0 = 0): check it here
                if any(dr[0] < Y0 - 1e-6 for dr in cor.ramp_d):
                    screened.append(f"{cname}: the current position already violates the order")
                    continue
                if cfg.screen_orders and not self._screen_times(cor, z0, vL):
                    screened.append(f"{cname}: no time window for the order")
                    continue
                if cfg.prune_ramps:
                    self._prune_ramps(cor, z0, vL)
                n_gap = n_ok.get((j, ia), 0)
                if n_gap >= cfg.max_gaps:
                    screened.append(f"{cname}: beyond max_gaps")
                    continue
                n_ok[(j, ia)] = n_gap + 1
                data = QPData(cfg.ds, vL, zref, 1.0 / (self.v_max - vL), 1.0 / cfg.eps_speed,
                              Y0, z0, p0, q0, 0.5 * w, cor.ymin, cor.ymax, cor.yref, cor.t_lo,
                              cor.t_hi, cor.ramp_c, cor.ramp_d, 10.0 * dv_ref, wy)
                needs_speed = io < len(onc) or ia > 0 or not (onc or adj)
                out.append(_Candidate(cname, data, s, needs_speed,
                                      platoon=tuple(str(tx.ids[i]) for i in leaders[: j + 1]),
                                      o_first=io > 0))
        self._timers["constraints"] += time.perf_counter() - tc
        if len(out) > cfg.max_candidates:
            screened.append(f"{len(out) - cfg.max_candidates} candidates beyond max_candidates")
        return out[: cfg.max_candidates], screened

    def _screen_ego_first(self, o: Vehicle, cor, vL, L, g0, w) -> bool:
        """Necessary condition for "ego first" (planner.md §4 case 1, made exact): the ego
        cannot reach the last window sample s_e before T_min = s_e/(vmax - vL) (dt/ds >= 1/
        (vmax - vL)), and there the ramp (gap falling with t) must still allow Y >= ymin."""
        k = np.flatnonzero(cor.win)
        if len(k) == 0 or cor.s[k[-1]] < 20.0:
            return True
        s_e = cor.s[k[-1]]
        T_min = s_e / (self.v_max - vL)
        gap = o.s0 + (o.v - vL) * T_min - s_e
        return gap >= g0 - (0.5 * w - cor.ymin[k[-1]]) * (L - g0) / w

    def _kin_bounds(self, s, z0, vL):
        """Bounds on the arrival time t_k at s_k from the kinematics alone: no earlier than at
        full acceleration to v_max, no later than at full braking to vL + eps (loosened by
        screen_slack, so that the discretisation of the QP never makes them too strict)."""
        cfg = self.cfg
        key = (len(s), s[1] - s[0], z0, vL)
        if getattr(self, "_kin_key", None) == key:
            return self._kin
        ds = s[1] - s[0]
        sl = 1.0 + cfg.screen_slack
        dv0 = 1.0 / z0
        dv_top = max(self.v_max - vL, dv0)
        dvf = np.minimum(np.sqrt(dv0 ** 2 + 2.0 * cfg.ax_max * sl * s), dv_top)
        dvs = np.maximum(np.sqrt(np.maximum(dv0 ** 2 + 2.0 * cfg.ax_min * sl * s, 0.0)),
                         cfg.eps_speed)
        cum = lambda iz: np.concatenate([[0.0], np.cumsum(0.5 * ds * (iz[:-1] + iz[1:]))])  # noqa: E731
        lo = cum(1.0 / dvf) / sl - cfg.screen_slack_t
        hi = cum(1.0 / dvs) * sl + cfg.screen_slack_t
        self._kin_key, self._kin = key, (lo, hi, 1.0 / dv_top / sl)
        return self._kin

    def _screen_times(self, cor, z0, vL) -> bool:
        """Necessary condition for a candidate order (planner.md §4 case 1 rough screen, made
        exact and generalised to every ramp): with Y_k >= ymin_k, each ramp row
        Y_k + c t_k <= d_k bounds t_k from one side (c > 0: "ego first" / "ego behind", an upper
        bound; c < 0: "O first" / "ego ahead", a lower bound); the next-leader rows bound t_k
        too, and so do the kinematics (_kin_bounds). Arrival times increase with
        dt/ds >= z_lo, so the earliest feasible arrival is L_k = max_j<=k (lo_j + (s_k - s_j)
        z_lo). The order is impossible (its QP infeasible) if L_k > hi_k anywhere. The limits
        are loosened by screen_slack(_t)."""
        cfg = self.cfg
        s = cor.s
        sl = 1.0 + cfg.screen_slack
        st = cfg.screen_slack_t
        lo, hi, z_lo = self._kin_bounds(s, z0, vL)
        lo = np.maximum(lo, cor.t_lo - st)
        hi = np.minimum(hi, cor.t_hi + st)
        with np.errstate(invalid="ignore", divide="ignore"):
            for c, d in zip(cor.ramp_c, cor.ramp_d):
                room = d - cor.ymin                    # c * t_k <= room
                fin = np.isfinite(room)
                if c > 1e-12:
                    hi = np.where(fin, np.minimum(hi, room / c * sl + st), hi)
                elif c < -1e-12:
                    lo = np.where(fin, np.maximum(lo, room / c / sl - st), lo)
                elif np.any(fin & (room < -1e-6)):
                    return False
        L = s * z_lo + np.maximum.accumulate(lo - s * z_lo)
        return bool(np.all(L <= hi))

    def _prune_ramps(self, cor, z0, vL) -> int:
        """Drop ramp rows that cannot bind (fewer QP rows, and a QP size that does not change
        with every far car): a ramp never below ymax over the kinematically possible arrival
        times [lo_k, hi_k], or everywhere at least as loose as another ramp kept (both affine
        in t_k: compared at lo_k and hi_k). Exact: the feasible set is unchanged."""
        lo, hi, _ = self._kin_bounds(cor.s, z0, vL)
        R = len(cor.ramp_c)
        if R == 0:
            return 0
        win = cor.win
        lo_w, hi_w = lo[win], hi[win]
        # bound of each ramp at both ends of the time range, on the window samples
        b_lo = np.array([d[win] - c * lo_w for c, d in zip(cor.ramp_c, cor.ramp_d)])
        b_hi = np.array([d[win] - c * hi_w for c, d in zip(cor.ramp_c, cor.ramp_d)])
        ymax = cor.ymax[win]
        drop = np.all(np.minimum(b_lo, b_hi) >= ymax[None, :] + 1e-6, axis=1)
        for r in range(R):
            if drop[r]:
                continue
            for i in range(R):
                if i == r or drop[i]:
                    continue
                tight = np.all(b_lo[i] <= b_lo[r] + 1e-9) and np.all(b_hi[i] <= b_hi[r] + 1e-9)
                if tight and (i < r or not (np.all(b_lo[r] <= b_lo[i] + 1e-9)
                                            and np.all(b_hi[r] <= b_hi[i] + 1e-9))):
                    drop[r] = True
                    break
        keep = np.flatnonzero(~drop)
        cor.ramp_c = [cor.ramp_c[i] for i in keep]
        cor.ramp_d = [cor.ramp_d[i] for i in keep]
        return int(drop.sum())

    def _initial(self, ctx, vL):
        """z0, p0, q0 from the measured state, clipped into C2-C5 (planner.md §2.2)."""
        cfg = self.cfg
        vx0 = min(max(ctx["vx"], vL + cfg.eps_speed), self.v_max)
        z0 = 1.0 / (vx0 - vL)
        ta = math.tan(math.radians(cfg.heading_max_deg))
        plim = 0.98 * min(ta * (1.0 + vL * z0), cfg.vy_max * z0)
        p0 = min(max(ctx["vy"] * z0, -plim), plim)
        prev = ctx["previous"]
        ax0 = 0.0
        if prev is not None and len(prev.t) and prev.t[0] <= ctx["t"] <= prev.t[-1]:
            ax0 = float(np.interp(ctx["t"], prev.t, prev.ax))
        ax0 = min(max(ax0, 0.9 * cfg.ax_min), 0.9 * cfg.ax_max)
        return z0, p0, -ax0 * z0 ** 3

    def _zbar_and_warm(self, ctx, cand: _Candidate, vL, leader_id, slot):
        """Linearisation point (planner.md §2.5 step 2) and warm start from the shifted last
        solution of this candidate (or of the last accepted plan), else a constant-acceleration
        speed profile towards vref."""
        cfg, d, s = self.cfg, cand.data, cand.s
        dv0 = 1.0 / d.z0
        dv_ref = 1.0 / d.zref
        a = 0.5 * (cfg.ax_max if dv0 < dv_ref else cfg.ax_min)
        dv = np.sqrt(np.maximum(dv0 ** 2 + 2.0 * a * s, cfg.eps_speed ** 2))
        dv = np.minimum(dv, dv_ref) if dv0 < dv_ref else np.maximum(dv, dv_ref)
        zbar = 1.0 / dv
        x0 = y0 = None
        last = self._slots.get(slot) or self._last
        if last is not None and last.leader_id == leader_id and ctx["t"] - last.t_abs < 30.0:
            shift = (ctx["ego"].x - last.x0) - last.vL * (ctx["t"] - last.t_abs)
            so = s + shift
            inside = so <= last.s[-1]
            vx_old = last.vL + 1.0 / last.sol.z
            vx = np.interp(so, last.s, vx_old)
            dv_old = np.clip(vx - vL, cfg.eps_speed, self.v_max - vL)
            zbar = np.where(inside, 1.0 / dv_old, zbar)
            if slot[0] == last.key[0]:
                o = last.sol
                Y = np.interp(so, last.s, o.Y)
                z = np.where(inside, np.interp(so, last.s, o.z), d.zref)
                Y[0], z[0] = d.Y0, d.z0
                tt = np.concatenate([[0.0], np.cumsum(0.5 * cfg.ds * (z[:-1] + z[1:]))])
                x0 = np.concatenate([Y, z, tt])
                if o.y is not None and last.key == slot:
                    y0 = self._qps[slot[0]].shift_duals(o.y, int(round(shift / cfg.ds)))
        zbar[0] = d.z0
        return np.clip(zbar, d.z_lo, d.z_hi), x0, y0

    def _fast_profile(self, d: QPData, N: int) -> np.ndarray:
        """zbar of a constant-acceleration (0.8 ax_max) profile up to 0.98 (v_max - vL)."""
        s = np.arange(N) * d.ds
        dv_top = 0.98 / d.z_lo
        dv = np.sqrt((1.0 / d.z0) ** 2 + 2.0 * 0.8 * self.cfg.ax_max * s)
        zbar = 1.0 / np.minimum(dv, max(dv_top, 1.0 / d.z0))
        zbar[0] = d.z0
        return np.clip(zbar, d.z_lo, d.z_hi)

    def _solve_one(self, qp: LethargyQP, d: QPData, zbar, x0, y0, slot, backend=None):
        tc = time.perf_counter()
        Px, q, Ax, l, u = qp.assemble(d, zbar, self.cfg)
        self._timers["constraints"] += time.perf_counter() - tc
        tq = time.perf_counter()
        if backend is None:
            self._zbar_loaded[slot] = zbar
            sol = self.backend.solve(qp, Px, q, Ax, l, u, x0, y0, slot=slot)
        else:
            sol = backend.solve(qp, Px, q, Ax, l, u, x0, y0)
        self._timers["qp"] += time.perf_counter() - tq
        self._iters += sol.iters
        if sol.status == "solved" and not np.all(np.isfinite(sol.x)):
            raise FloatingPointError("non-finite solver output")
        return sol

    def _solve_passes(self, qp, d: QPData, zdes, x0, y0, slot, needs_speed=True) -> Solution:
        """Hard QP with C3/weights linearised at zbar, then re-linearised at the solution
        (planner.md §2.5 steps 3-4). The linearisation already factorised for this candidate
        is reused while it is within stale_tol of the wanted one: the tangent band of C3 is an
        inner approximation at any zbar (planner.md §2.3), so this only costs a little
        conservativeness and saves the KKT refactorisation. A candidate OSQP did not solve is
        re-solved by the fallback solver, and stays with it while its size is unchanged."""
        cfg = self.cfg
        backend = self.fallback_backend if slot in self._hard else None
        zst = None if backend else self._zbar_loaded.get(slot)
        stale = zst is not None and np.max(np.abs(zst - zdes) / zdes) <= cfg.stale_tol
        zbar = zst if stale else zdes
        sol = self._solve_one(qp, d, zbar, x0, y0, slot, backend)
        if sol.status != "solved" and stale:             # linearisation too far off: redo
            zbar = zdes
            sol = self._solve_one(qp, d, zbar, None, None, slot)
        if sol.status != "solved" and backend is None and self.fallback_backend is not None:
            backend = self.fallback_backend             # OSQP stalled: interior point
            self._hard.add(slot)
            sol = self._solve_one(qp, d, zbar, None, None, slot, backend)
        if sol.status != "solved" and cfg.fast_relin and needs_speed:
            # planner.md §2.3/§4 case R4: the tangent band of C3 is empty for speeds above
            # 1.5x the linearisation point; a plan that must speed up to v_max (go first) needs
            # zbar near 1/(v_max - vL): one more try linearised on a full-acceleration profile
            zbar = self._fast_profile(d, qp.N)
            sol = self._solve_one(qp, d, zbar, None, None, slot, backend)
        passes = cfg.relin_passes if sol.status == "solved" else 0
        if backend is not None and x0 is not None and zbar is zdes and not cfg.relin_fallback_warm:
            # interior-point solve linearised at the shifted previous solution: the tangent
            # band is an inner approximation at any zbar (planner.md §2.3), so the plan is
            # valid; the next replan re-linearises at this solution (the receding horizon
            # does the SQP pass), and the extra interior-point solve is saved
            passes = 0
        for _ in range(passes):
            znew = np.clip(sol.z, d.z_lo, d.z_hi)
            if np.max(np.abs(znew - zbar) / zbar) <= cfg.relin_tol:
                break
            sol2 = self._solve_one(qp, d, znew, None, None, slot, backend)
            if sol2.status != "solved":
                break
            zbar, sol = znew, sol2
        return sol

    def _solve_candidates(self, ctx, cands, vL, leader_id, screened):
        """Solve every candidate (2 passes, planner.md §2.5 steps 3-4), verify, keep the
        cheapest verified plan. Each candidate order has its own solver slot (factorisation,
        linearisation point, warm start)."""
        cfg, w = self.cfg, self.road.lane_width
        best, reasons, errors = None, list(screened), []
        for cand in cands:
            key = cand.data.key(cfg.lat_accel_rows)
            qp = self._qps.pop(key, None) or LethargyQP(key, cfg.ds)
            self._qps[key] = qp                                    # most recent last
            if len(self._qps) > cfg.max_slots:
                del self._qps[next(iter(self._qps))]
            slot = (key, cand.name)
            if cand.o_first and cfg.o_first_fallback and self.fallback_backend is not None:
                self._hard.add(slot)          # straight to the interior-point solver
            zdes, x0, y0 = self._zbar_and_warm(ctx, cand, vL, leader_id, slot)
            try:
                sol = self._solve_passes(qp, cand.data, zdes, x0, y0, slot, cand.needs_speed)
            except Exception as exc:          # noqa: BLE001 - solver errors become a status
                errors.append(f"{cand.name}: {type(exc).__name__}: {exc}")
                continue
            if sol.status != "solved":
                reasons.append(f"{cand.name}: QP {sol.status}")
                continue
            self._remember(slot, _Last(ctx["t"], ctx["ego"].x, vL, leader_id, cand.s, sol,
                                       slot, cand.data))
            te = time.perf_counter()
            tr = extract(cand.s, sol.Y, sol.z, sol.p, sol.q, ctx["t"], ctx["ego"].x,
                         vL, w, cfg.output_dt, cfg.tail_time)
            self._timers["extract"] += time.perf_counter() - te
            tv = time.perf_counter()
            t_hor = float(tr.t[-1]) - cfg.tail_time      # horizon end (the tail follows)
            ver = verify(tr, ctx["obs"], self.lE, self.wE, w, self.v_max, cfg, t_to=t_hor)
            self._timers["verify"] += time.perf_counter() - tv
            if not ver.ok:
                reasons.append(f"{cand.name}: verification failed: {ver.reason}")
                continue
            cand.sol, cand.traj = sol, tr
            if best is None or sol.obj < best.sol.obj:
                best, best_slot, best_hor = cand, slot, t_hor
        if best is None:
            if errors:
                raise _SolverError("; ".join(errors))
            return None, reasons
        self._last = self._slots[best_slot]
        self._overtaking = best.platoon
        self._issued = (best.traj, best_hor)
        return best, reasons

    def _remember(self, slot, last: _Last) -> None:
        """Keep the last solution per slot; drop the oldest slots beyond max_slots."""
        self._slots.pop(slot, None)
        self._slots[slot] = last
        while len(self._slots) > self.cfg.max_slots:
            old = next(iter(self._slots))
            del self._slots[old]
            self._zbar_loaded.pop(old, None)
            self._hard.discard(old)
            self.backend.forget(old)

    def _fallback(self, ctx, status, reason) -> PlanResult:
        """planner.md §4: keep the previous plan while it verifies; abort a started overtake;
        otherwise no plan (the driver then follows the leader in ACC).

        extra["drop_previous"] is True when `previous` was given but no longer verifies: the
        reference being tracked is unsafe and should not be kept."""
        t, ego, cfg, w = ctx["t"], ctx["ego"], self.cfg, self.road.lane_width
        prev = ctx["previous"]
        extra = {}
        if prev is not None and len(prev.t) > 1 and prev.t[0] <= t and prev.t[-1] >= t + 1.0:
            xp, yp, _, _ = prev.at(t)
            if abs(xp - ego.x) < 5.0 and abs(yp - ego.y) < 0.5:
                tv = time.perf_counter()
                t_to = self._issued[1] if self._issued[0] is prev else None
                ver = verify(prev, ctx["obs"], self.lE, self.wE, w, self.v_max, cfg, t_from=t,
                             t_to=t_to)
                self._timers["verify"] += time.perf_counter() - tv
                if ver.ok:
                    return PlanResult(t, "kept_previous", True, 0.0, 0,
                                      reason=f"{status}: {reason}", trajectory=prev)
                reason = f"{reason}; previous plan rejected: {ver.reason}"
            else:
                reason = f"{reason}; previous plan rejected: ego off it"
            extra["drop_previous"] = True
        if ctx["in_left"]:
            tx = ctx["tx"]
            lead = None
            if ctx["leaders"]:
                i = ctx["leaders"][0]
                lead = (float(tx.x[i] - tx.vx[i] * (tx.t - t)), float(tx.vx[i]), float(tx.length[i]))
            tr, ok, desc = abort_plan(t, ego.x, ego.y, ctx["vx"], lead, ctx["obs"],
                                      self.lE, self.wE, w, self.v_max, cfg)
            if tr is not None:
                self._issued = (tr, None)
                return PlanResult(t, "abort", True, 0.0, 0,
                                  reason=f"{status}: {reason}; abort ({desc})", trajectory=tr,
                                  extra={"abort_verified": ok})
        return PlanResult(t, status, False, 0.0, 0, reason=reason, extra=extra)


class _SolverError(RuntimeError):
    pass
