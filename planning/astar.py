"""Anytime A* in the style of STRAP, with goal attempting and dynamic stacking.

- ``f = g + h`` with the admissible :class:`~planning.heuristic.Heuristic`;
  duplicate detection on ``(cells, bases, arm)``.
- Expansion: :func:`planning.expansion.expand` (Algorithm 1).
- Goal attempting: from every expanded node a fast completion is tried, the
  cost-aware greedy one first and MCTS (on a fifth of the remaining time, or a
  slice of the iteration budget) when greedy gets stuck; the completed plan is
  pruned, kept as incumbent if cheaper, and its first successor is pushed.
- Anytime: on time-out or budget the incumbent is returned; the search stops
  early once the best open ``f`` cannot beat the incumbent, and (wall-clock runs
  only) then keeps proposing neighbours of the incumbent until they stall: the
  proof holds only for the buffers the search sampled.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planning.carry import improve_by_carrying
from planning.dense import park_search
from planning.expansion import FreeSpace, expand
from planning.greedy import greedy_complete
from planning.heuristic import Heuristic
from planning.improve import lns_candidate
from planning.mcts import mcts_solve
from planning.order import best_order
from planning.plan import Progress
from planning.problem import Problem
from planning.refine import buffer_optimality, prune, reorder
from planning.simulate import simulate, simulate_valid
from planning.state import Act, State, apply, initial_state, is_goal


@dataclass
class _Node:
    state: State
    g: float
    parent: _Node | None
    act: Act | None
    depth: int = 0

    def path(self) -> list[Act]:
        out: list[Act] = []
        n, parent = self, self.parent
        while parent is not None:
            assert n.act is not None  # only the root has no action
            out.append(n.act)
            n, parent = parent, parent.parent
        return out[::-1]


@dataclass
class SearchResult:
    actions: list[Act] | None
    cost: float | None
    expansions: int
    first_solution_seconds: float | None
    final_cost_seconds: float | None
    history: list[tuple[float, float]] = field(default_factory=list)
    proved_optimal: bool = False  # within the sampled graph


@dataclass
class SearchConfig:
    n_buf: int = 4
    budget: int | None = None  # expansions
    goal_attempts: bool = True
    greedy_noise: float = 0.15
    greedy_tries: int = 2
    mcts_iterations: int = 200  # per attempt under a budget
    mcts_iterations_with_incumbent: int = 20
    refine_incumbents: bool = True
    buffer_opt_incumbents: bool = False
    reorder_incumbents: bool = True
    carry_incumbents: bool = True  # carry insertion (planning.carry) on every new incumbent
    carry_rounds: int = 3  # hill-climbing rounds of carry insertion per incumbent
    carry_lookahead: int = 0  # stepping stones per local optimum of carry insertion on incumbents
    order_nodes: int = 2000  # search nodes for the exact best order of every new incumbent (0: off)
    incumbent_refine_seconds: float = 0.25  # wall-time cap on refining one new incumbent
    refine_window: float = (
        0.1  # candidates up to this much costlier than the incumbent get refined too
    )
    progress_every: float = 0.25
    park_expansions: int = 200  # parking search (planning.dense) while there is no plan (0: off)
    park_share: float = 1.0  # of the remaining search time, at most, for one parking search
    attempt_share: float = 0.15  # most of the wall time goal attempts may take once a plan exists
    lns_share: float = 0.7  # most of the wall time incumbent improvement may take
    refine_share: float = (
        0.3  # of the time limit, kept for the final refinement (planning.api.plan)
    )
    polish_stall: float = 0.25  # after the search is exhausted: keep improving the incumbent until
    # this share of the time limit passes without a gain (0: stop at once)


def astar(
    p: Problem,
    rng: np.random.Generator,
    time_limit: float,
    config: SearchConfig | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    no_plan_limit: float | None = None,
) -> SearchResult:
    """``time_limit`` bounds the search; while it has no plan at all it may go on up to
    ``no_plan_limit`` (the caller's refinement share: nothing to refine without a plan)."""
    cfg = config or SearchConfig()
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    no_plan_deadline = t0 + max(time_limit, no_plan_limit or 0.0)
    h = Heuristic(p)
    start = initial_state(p)
    counter = itertools.count()
    root = _Node(start, 0.0, None, None)
    open_heap: list[tuple[float, int, _Node]] = [(h(start), next(counter), root)]
    best_g: dict[tuple, float] = {start.key: 0.0}
    inc_cost: float | None = None
    inc_acts: list[Act] | None = None
    history: list[tuple[float, float]] = []
    first_t: float | None = None
    final_t: float | None = None
    expansions = 0
    last_report = t0
    proved = False
    attempt_time = 0.0
    lns_time = 0.0
    timed = cfg.budget is None  # under a budget every decision must be repeatable
    inc_trace = None

    def offer(acts: list[Act], now: float) -> None:
        nonlocal inc_cost, inc_acts, inc_trace, first_t, final_t
        trace = simulate(p, acts, start)
        if trace is None:
            return
        cost = trace.total
        if inc_cost is not None and cost >= inc_cost * (1.0 + cfg.refine_window) - 1e-9:
            return
        if cfg.refine_incumbents:
            budget_end = (
                min(deadline, time.perf_counter() + cfg.incumbent_refine_seconds) if timed else None
            )
            acts = prune(p, acts, start, deadline=budget_end)
            if cfg.buffer_opt_incumbents:
                acts = buffer_optimality(p, acts, start, max_passes=2, deadline=budget_end)
            if cfg.reorder_incumbents:
                acts = reorder(
                    p, acts, start, deadline=budget_end, max_passes=2, widths=(1,), two_opt=False
                )
            if cfg.carry_incumbents:
                acts = improve_by_carrying(
                    p,
                    acts,
                    start,
                    deadline=budget_end,
                    max_rounds=cfg.carry_rounds,
                    lookahead=cfg.carry_lookahead,
                )
            if cfg.order_nodes:
                acts = best_order(p, acts, start, node_limit=cfg.order_nodes, deadline=budget_end)
            trace = simulate_valid(p, acts, start)
            cost = trace.total
        if inc_cost is None or cost < inc_cost - 1e-9:
            inc_cost, inc_acts, inc_trace = cost, list(acts), trace
            elapsed = now - t0
            if first_t is None:
                first_t = elapsed
            final_t = elapsed
            history.append((elapsed, cost))
            if on_progress:
                on_progress(
                    Progress(
                        elapsed,
                        expansions,
                        inc_cost,
                        open_heap[0][0] if open_heap else None,
                        "new incumbent",
                    )
                )

    while open_heap:
        now = time.perf_counter()
        if now > (deadline if inc_cost is not None else no_plan_deadline) or (
            cfg.budget is not None and expansions >= cfg.budget
        ):
            break
        if should_stop is not None and should_stop():
            break
        f, _, node = heapq.heappop(open_heap)
        if node.g > best_g.get(node.state.key, float("inf")) + 1e-12:
            continue
        if inc_cost is not None and f >= inc_cost - 1e-9:
            proved = True
            break
        s = node.state
        if is_goal(p, s):
            offer(node.path(), now)
            continue
        expansions += 1
        fs = FreeSpace(p, s)
        last_obj = node.act.obj if node.act is not None else -1
        for a in expand(p, s, rng, cfg.n_buf, last_obj=last_obj, fs=fs):
            s2, c = apply(p, s, a)
            g2 = node.g + c
            k2 = s2.key
            if g2 < best_g.get(k2, float("inf")) - 1e-12:
                f2 = g2 + h(s2)
                if inc_cost is not None and f2 >= inc_cost - 1e-9:
                    continue
                best_g[k2] = g2
                child = _Node(s2, g2, node, a, node.depth + 1)
                heapq.heappush(open_heap, (f2, next(counter), child))
                if is_goal(p, s2):
                    offer(child.path(), time.perf_counter())
        if cfg.goal_attempts and (
            inc_cost is None or not timed or attempt_time <= cfg.attempt_share * (now - t0)
        ):
            ta = time.perf_counter()
            _goal_attempt(
                p,
                node,
                rng,
                cfg,
                deadline if inc_cost is not None else no_plan_deadline,
                offer,
                open_heap,
                best_g,
                h,
                counter,
                inc_cost,
            )
            attempt_time += time.perf_counter() - ta
        lns_due = not timed or lns_time <= cfg.lns_share * (now - t0)
        if cfg.lns_share > 0 and inc_acts and inc_trace is not None and lns_due:
            ta = time.perf_counter()
            cand = lns_candidate(p, inc_acts, inc_trace.states, rng, cfg.n_buf)
            if cand is not None:
                offer(cand, time.perf_counter())
            lns_time += time.perf_counter() - ta
        now = time.perf_counter()
        if on_progress and now - last_report >= cfg.progress_every:
            last_report = now
            on_progress(
                Progress(now - t0, expansions, inc_cost, open_heap[0][0] if open_heap else None)
            )
    if not open_heap and inc_cost is not None:
        proved = True
    if proved and timed and cfg.polish_stall > 0 and inc_acts:
        _polish(
            p,
            rng,
            cfg,
            deadline,
            cfg.polish_stall * time_limit,
            should_stop,
            offer,
            lambda: (inc_acts, inc_trace, inc_cost),
        )
    return SearchResult(inc_acts, inc_cost, expansions, first_t, final_t, history, proved)


def _polish(
    p: Problem,
    rng: np.random.Generator,
    cfg: SearchConfig,
    deadline: float,
    stall: float,
    should_stop: Callable[[], bool] | None,
    offer,
    incumbent,
) -> None:
    """After the A* has exhausted its sampled graph: the best plan is optimal only
    among the buffers it sampled, so keep proposing neighbours (outside that graph)
    until ``stall`` seconds pass without a gain or the time is up."""
    last_gain = time.perf_counter()
    while True:
        now = time.perf_counter()
        if now > deadline or now - last_gain > stall or (should_stop is not None and should_stop()):
            return
        acts, trace, cost = incumbent()
        cand = lns_candidate(p, acts, trace.states, rng, cfg.n_buf)
        if cand is not None:
            offer(cand, time.perf_counter())
            if incumbent()[2] < cost - 1e-9:
                last_gain = time.perf_counter()


def _goal_attempt(
    p: Problem,
    node: _Node,
    rng: np.random.Generator,
    cfg: SearchConfig,
    deadline: float,
    offer,
    open_heap,
    best_g,
    h,
    counter,
    inc_cost,
) -> None:
    s = node.state
    prefix = node.path()
    tails: list[list[Act]] = []
    for k in range(cfg.greedy_tries):
        tail = greedy_complete(p, s, rng, noise=0.0 if k == 0 else cfg.greedy_noise)
        if tail is not None:
            tails.append(tail)
            # offered at once, not after the other tries: the first plan of a large scene
            # comes one greedy completion earlier (the tries use no incumbent, so a run
            # under a budget makes the same decisions either way)
            offer(prefix + tail, time.perf_counter())
        elif inc_cost is None and cfg.park_expansions:
            break  # no plan yet: the parking search below is the better second try
    if not tails and inc_cost is None and cfg.park_expansions:
        # no plan yet and the greedy is stuck: a dense scene, most likely; the parking
        # search (planning.dense) finds a first plan there in tens of milliseconds
        now = time.perf_counter()
        timed = cfg.budget is None  # under a budget: the node cap alone, repeatable
        park_end = now + cfg.park_share * max(0.0, deadline - now) if timed else None
        tail = park_search(p, s, max_expansions=cfg.park_expansions, deadline=park_end)
        if tail is not None:
            tails.append(tail)
            offer(prefix + tail, time.perf_counter())
    if not tails:
        # MCTS as the fallback: a fifth of the remaining time while there is no plan
        # yet, a short bounded try once there is one (it then only adds diversity)
        now = time.perf_counter()
        iters = cfg.mcts_iterations if (cfg.budget is not None or inc_cost is not None) else None
        if inc_cost is not None:
            iters = cfg.mcts_iterations_with_incumbent
        res = mcts_solve(
            p, s, rng, deadline=now + max(0.0, deadline - now) / 5.0, max_iterations=iters
        )
        if res.actions is not None:
            tails.append(res.actions)
            offer(prefix + res.actions, time.perf_counter())
    if tails:
        # push the first successor of the (first) attempt so the search can follow it
        a = tails[0][0] if tails[0] else None
        if a is not None:
            s2, c = apply(p, s, a)
            g2 = node.g + c
            if g2 < best_g.get(s2.key, float("inf")) - 1e-12:
                best_g[s2.key] = g2
                heapq.heappush(
                    open_heap, (g2 + h(s2), next(counter), _Node(s2, g2, node, a, node.depth + 1))
                )
