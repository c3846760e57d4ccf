"""A faithful fast evaluation of a ``control.InterconnectedSystem`` of declared blocks.

python-control evaluates an interconnection by sweeping every block up to n+1 times until the
signals stop changing, once for ``_out`` and again for ``_rhs``: ~55 µs per call for a power
train. Here the same equations are evaluated once per sample in a fixed order found from the
blocks' declared direct feedthrough (``block.feedthrough``: output name -> input names, set by
:func:`powertrain.blocks.block`). The signals computed are those of ``connect_map``,
``input_map`` and ``output_map`` of the interconnection, so the results equal python-control's
(tested to round-off). A dependency cycle through feedthrough paths is an algebraic loop and is
refused when the schedule is built.

:meth:`InterconnectSchedule.compile` goes one step further: it writes that ordered pass out as
straight-line Python (one local variable per signal, unpacked from each block's outputs, the
connection gains inlined, constant state slices, an empty tuple as the state of a block
without one) and compiles it once, so a sample costs little more than the block functions
themselves. The generated source is kept in ``schedule.source`` for inspection.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import math
import os
import stat
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from control.nlsys import InterconnectedSystem

from .errors import ContractError

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Call:
    """One evaluation of a block's output function, keeping the outputs that became final."""

    block: int
    out_local: tuple[int, ...]   # indices into the block's output vector
    out_global: tuple[int, ...]  # the same outputs in the interconnection's output list


Plan = tuple[tuple[tuple[int, float], ...], ...]


def _gather_plan(matrix: np.ndarray) -> tuple[tuple[int, ...] | None, Plan]:
    """Sources of each row of a connection matrix: (index, gain) pairs per row, plus plain
    indices when every row is a single unit-gain source (the common, fastest case)."""
    rows = tuple(tuple((int(j), float(row[j])) for j in np.flatnonzero(row)) for row in matrix)
    simple = all(len(r) == 1 and r[0][1] == 1.0 for r in rows)
    return (tuple(r[0][0] for r in rows) if simple else None), rows


def _gatherer(plan: tuple[tuple[int, ...] | None, Plan]) -> Callable[[list[float]], Any]:
    """A fast function w -> the block's input sequence (C-level itemgetter when possible)."""
    idx, rows = plan
    if idx is not None:
        if len(idx) == 0:
            return lambda w: ()
        if len(idx) == 1:
            i0 = idx[0]
            return lambda w: (w[i0],)
        return itemgetter(*idx)
    return lambda w: [sum(g * w[i] for i, g in r) for r in rows]


class InterconnectSchedule:
    """Evaluate an interconnection of feedthrough-declared blocks in one ordered pass.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        An interconnection whose every block carries a ``feedthrough`` mapping and whose
        functions accept plain Python sequences for ``x`` and ``u``.

    Raises
    ------
    ContractError
        If a block lacks the declaration or the feedthrough paths form an algebraic loop.
    """

    def __init__(self, sys: InterconnectedSystem) -> None:
        self.sys = sys
        blocks = sys.syslist
        self._blocks = blocks
        n_out = sys.connect_map.shape[1]
        self._n_out = n_out
        # Per-block slices into the stacked block inputs, outputs and states.
        offsets = list(zip(sys.input_offset, sys.output_offset, sys.state_offset, blocks,
                           strict=True))
        self._in_slices = [(i, i + b.ninputs) for i, _, _, b in offsets]
        self._out_slices = [(o, o + b.noutputs) for _, o, _, b in offsets]
        self._x_slices = [(s, s + b.nstates) for _, _, s, b in offsets]
        # Every block input is a combination of block outputs (connect_map) and system inputs
        # (input_map); with the signal vector w = [block outputs, system inputs] it is a row of
        # [connect_map, input_map] applied to w.
        full = np.hstack([sys.connect_map, sys.input_map])
        self._in_plans = [_gather_plan(full[a:b]) for a, b in self._in_slices]
        # System outputs read [block outputs, block inputs].
        self._y_plan = _gather_plan(sys.output_map)
        self._y_reads_inputs = any(i >= n_out for r in self._y_plan[1] for i, _ in r)
        self._calls = self._build_schedule(full)
        self._stateful = [i for i, b in enumerate(blocks) if b.nstates > 0]
        self._prepare()
        self.source = ""
        self._compiled: Callable[..., tuple[list[float], list[float]]] | None = None
        #: After :meth:`compile`: ``(t, x, u) -> (y, kept)``, the outputs and what the state
        #: update reads from the pass, and ``(t, x, kept) -> x_next``, the update from them;
        #: together the same as the compiled evaluator, for a host that asks for the outputs
        #: at several inputs and steps from the last only (a master's refresh).
        self.outputs_fn: Callable[..., tuple[list[float], tuple[Any, ...]]] | None = None
        self.update_fn: Callable[..., list[float]] | None = None
        self._numba: tuple[Callable[..., Any], ...] | None = None  # () when not possible
        self._numba_arrays: tuple[Callable[..., Any], Callable[..., Any]] | None = None

    # -- construction -------------------------------------------------------------------------
    def _build_schedule(self, full: np.ndarray) -> tuple[_Call, ...]:
        sys = self.sys
        n_out = self._n_out
        sources_of_input = [set(np.flatnonzero(full[i, :n_out]).tolist())
                            for i in range(full.shape[0])]
        deps: list[list[set[int]]] = []  # per block, per output: global input indices needed
        for bi, blk in enumerate(self._blocks):
            ft = getattr(blk, "feedthrough", None)
            if ft is None:
                raise ContractError(sys.name, f"block '{blk.name}' declares no feedthrough")
            a, _ = self._in_slices[bi]
            per_out = []
            for name in blk.output_labels:
                needed = ft.get(name, ())
                unknown = [n for n in needed if n not in blk.input_index]
                if unknown:
                    raise ContractError(
                        sys.name, f"block '{blk.name}' output '{name}' declares feedthrough "
                        f"from unknown inputs {unknown}")
                per_out.append({a + blk.input_index[n] for n in needed})
            deps.append(per_out)
        self._deps, self._sources_of_input = deps, sources_of_input
        self._full = full
        final = [False] * n_out
        calls: list[_Call] = []
        consumed = set().union(*sources_of_input) if sources_of_input else set()

        def ready_outputs(bi: int) -> tuple[list[int], int]:
            a, b = self._out_slices[bi]
            pending = [k for k in range(b - a) if not final[a + k]]
            ready = [k for k in pending
                     if all(final[s] for i in deps[bi][k] for s in sources_of_input[i])]
            return ready, len(pending)

        while not all(final):
            # a block whose pending outputs are all ready is evaluated once for all of them;
            # only when none is, a block is evaluated for part of its outputs
            state = [ready_outputs(bi) for bi in range(len(self._blocks))]
            whole = [bi for bi, (r, n) in enumerate(state) if r and len(r) == n]
            part = [bi for bi, (r, n) in enumerate(state) if r]
            # a partial call only pays if it unblocks another block; outputs read by nobody
            # but the system outputs wait for the block's last call
            needed = [bi for bi in part
                      if any(self._out_slices[bi][0] + k in consumed for k in state[bi][0])]
            chosen = whole[:1] or needed[:1] or part[:1]
            if not chosen:
                stuck = sorted({self._blocks[bi].name for bi, (_, n) in enumerate(state) if n})
                raise ContractError(
                    sys.name, "algebraic loop: the direct-feedthrough paths through blocks "
                    f"{stuck} form a cycle; break it with a state (a sample delay)")
            bi = chosen[0]
            a, _ = self._out_slices[bi]
            ready = state[bi][0]
            for k in ready:
                final[a + k] = True
            calls.append(_Call(bi, tuple(ready), tuple(a + k for k in ready)))
        return tuple(calls)

    def system_feedthrough(self) -> dict[str, tuple[str, ...]]:
        """For each system output, the system inputs it depends on directly (through chains
        of block feedthrough), for a master's ordering and loop detection."""
        n_out = self._n_out
        full = self._full
        ext = [set(np.flatnonzero(full[i, n_out:]).tolist()) for i in range(full.shape[0])]
        owner = {}
        for bi, (a, b) in enumerate(self._out_slices):
            for k in range(b - a):
                owner[a + k] = (bi, k)
        memo: dict[int, set[int]] = {}

        def of_input(i: int) -> set[int]:
            got = set(ext[i])
            for j in self._sources_of_input[i]:
                got |= of_output(j)
            return got

        def of_output(j: int) -> set[int]:
            if j not in memo:
                memo[j] = set()  # acyclic (checked when built); guards recursion anyway
                bi, k = owner[j]
                memo[j] = set().union(*(of_input(i) for i in self._deps[bi][k]))
            return memo[j]

        names = self.sys.input_labels
        result = {}
        for row, out_name in zip(self.sys.output_map, self.sys.output_labels, strict=True):
            got: set[int] = set()
            for c in np.flatnonzero(row):
                got |= of_output(int(c)) if c < n_out else of_input(int(c) - n_out)
            result[out_name] = tuple(names[i] for i in sorted(got))
        return result

    # -- evaluation ---------------------------------------------------------------------------
    def _prepare(self) -> None:
        """Flatten the call list into tuples of everything a call needs (speed)."""
        blocks = self._blocks
        self._plan_calls = tuple(
            (blocks[c.block].outfcn, blocks[c.block]._current_params, *self._x_slices[c.block],
             _gatherer(self._in_plans[c.block]),
             tuple(zip(c.out_local, c.out_global, strict=True)))
            for c in self._calls)
        self._plan_updates = tuple(
            (blocks[bi].updfcn, blocks[bi]._current_params, *self._x_slices[bi],
             _gatherer(self._in_plans[bi])) for bi in self._stateful)
        self._y_gather = _gatherer(self._y_plan)
        self._in_gathers = tuple(_gatherer(p) for p in self._in_plans)

    def signals(self, t: float, x: Sequence[float], u: Sequence[float]) -> list[float]:
        """All block outputs followed by the system inputs, at state ``x`` and input ``u``.

        Parameters
        ----------
        t : float
            Time [s].
        x : sequence of float
            Stacked state of the interconnection.
        u : sequence of float
            System input, in the order of ``sys.input_labels``.

        Returns
        -------
        list of float
            The signal vector w = [block outputs, system inputs].
        """
        w = [0.0] * self._n_out
        w.extend(u)
        for fn, params, a, b, gather, outs in self._plan_calls:
            y = fn(t, x[a:b], gather(w), params)
            for k, g in outs:
                w[g] = y[k]
        return w

    def outputs(self, w: list[float]) -> list[float]:
        """System outputs from a signal vector returned by :meth:`signals`."""
        if not self._y_reads_inputs:
            return list(self._y_gather(w))
        # output_map columns are [block outputs, block inputs]: rebuild the block inputs
        ylist = w[: self._n_out] + [v for g in self._in_gathers for v in g(w)]
        return list(self._y_gather(ylist))

    def update(self, t: float, x: list[float], w: list[float]) -> list[float]:
        """Next state (discrete time) or state derivative (continuous), from :meth:`signals`."""
        nxt = list(x)
        for fn, params, a, b, gather in self._plan_updates:
            nxt[a:b] = fn(t, x[a:b], gather(w), params)
        return nxt

    # -- compiled straight-line evaluation ----------------------------------------------------
    def compile(self) -> Callable[[float, Sequence[float], Sequence[float]],
                                  tuple[list[float], list[float]]]:
        """A function ``(t, x, u) -> (y, x_next)``: system outputs and next state (derivative
        for a continuous system) in one pass, generated from this schedule.

        The same pass is also generated in two parts, :attr:`outputs_fn` and
        :attr:`update_fn`: the outputs with the block inputs the state updates read, then the
        updates from those (the same calls with the same values, so the same results).

        Returns
        -------
        callable
            The compiled evaluator; the same every call (built once).
        """
        if self._compiled is not None:
            return self._compiled
        self.source, env = self._source(kernels=None)
        exec(compile(self.source, f"<schedule {self.sys.name}>", "exec"), env)
        self._compiled = env["evaluate"]
        self.outputs_fn, self.update_fn = env["outputs"], env["update"]
        return self._compiled

    def compile_numba(self) -> tuple[Callable[..., Any], Callable[..., Any],
                                     Callable[..., Any]] | None:
        """The pass of :meth:`compile` compiled with numba from the blocks' compiled twins
        (``block.kernel``, :mod:`powertrain.kernels`): ``(evaluate, outputs, update)`` with
        the signatures of :meth:`compile`'s, over tuples of floats (``x`` a tuple; ``y``,
        ``x_next`` tuples). None when a block has no twin (a user's own block: the Python
        pass serves) or the stateful blocks' states do not follow one another in order.

        The same block functions on the same values, so the same results bit for bit
        (``tests/powertrain/test_pt_compiled.py``). The pass is written as a module into a
        private cache folder (:func:`_cache_folder`), named by the hash of its text and of
        the files whose code it holds (``kernels.PASS_SOURCES``), and compiled with numba's
        disk cache: about 6 s the first time, then loaded in ~0.3 s (without a usable folder
        it is compiled in memory at each load).
        """
        if self._numba is not None:
            return self._numba or None
        blocks = self._blocks
        slices = [self._x_slices[bi] for bi in self._stateful]
        covered = [k for a, b in slices for k in range(a, b)]
        if (any(getattr(b, "kernel", None) is None for b in blocks)
                or covered != list(range(self.sys.nstates)) or self.sys.nstates == 0):
            self._numba = ()
            return None
        from . import kernels

        found = [(getattr(kernels, b.kernel.out),
                  getattr(kernels, b.kernel.upd) if b.kernel.upd else None,
                  b.kernel.constants(b._current_params)) for b in blocks]
        source, env = self._source(kernels=found)
        evaluate, outputs, update, arrays = _compiled_pass(self.sys.name, source, env)
        self._numba, self._numba_arrays = (evaluate, outputs, update), arrays
        return self._numba

    @property
    def kept_size(self) -> int:
        """How many block inputs the state updates read (the flat ``kept`` of
        :meth:`compile_numba_arrays`)."""
        return sum(len(self._in_plans[bi][1]) for bi in self._stateful)

    @property
    def buffer_size(self) -> int:
        """Length of the buffers of :meth:`compile_numba_arrays`."""
        return self.sys.nstates + self.sys.ninputs + self.kept_size + self.sys.noutputs + 1

    def compile_numba_arrays(self) -> tuple[Callable[..., Any], Callable[..., Any]] | None:
        """The compiled pass over arrays, for a host that steps it every macro step (issue 14):
        ``(advance_arrays, outputs_arrays)`` from the module of :meth:`compile_numba` (None
        where that is None).

        Both work on float64 buffers of :attr:`buffer_size`: the state ``x`` (``nstates``),
        the input ``ku`` of the last outputs (``ninputs``), the block inputs ``kept`` the
        state updates read from that pass (:attr:`kept_size`, flat, in the order of
        ``outputs``' second result), the outputs ``y`` (``noutputs``) and a flag, in this
        order.
        ``advance_arrays(k0, n, ts, t_out, hit, b, u)`` advances ``x`` over the samples
        ``k0 .. k0+n-1`` (period ``ts`` [s]) with the input ``u`` (a float64 array), the first
        sample by ``update`` from ``kept`` when ``hit`` and ``u`` equals ``ku`` (element by
        element, as a tuple compares), else by ``evaluate``; then writes the outputs at
        ``t_out`` into ``y``, their ``kept`` and ``ku = u``. ``outputs_arrays(t, hit, b, u,
        s)`` writes the outputs at ``x`` and ``u`` the same way, or leaves ``b`` as it is when
        ``hit`` and ``u`` equals ``ku``; then it writes into ``s`` the buffer the next sample
        gives if its input is ``ku`` (the state by ``update`` from ``kept``, the outputs at it
        with ``ku``), with the flag 1 (0: not finite, nothing else written). Each returns the
        sum of the inputs, outputs (and the new state), finite when every value is, and
        writes nothing into ``b`` when it is not. The same block calls on the same values as
        the tuple pass, so the same results bit for bit (the compiled twins take no time: the
        time arguments are the tuple pass's).
        """
        if self.compile_numba() is None:
            return None
        return self._numba_arrays

    def _source(self, kernels: list[tuple[Any, Any, np.ndarray]] | None
                ) -> tuple[str, dict[str, Any]]:
        """The straight-line source of :meth:`compile` (``kernels`` None: the blocks' Python
        functions) or of :meth:`compile_numba` (``kernels``: per block its compiled ``out``,
        ``upd`` and constants), and the names it reads."""
        blocks = self._blocks
        compiled = kernels is not None
        n_out = self._n_out
        n_u = self.sys.ninputs
        env: dict[str, Any] = {}

        done: set[int] = set()

        def sig(j: int) -> str:  # signal j of w = [block outputs, system inputs]
            if j >= n_out:
                return f"u{j - n_out}"
            # not computed yet: an input the outputs taken from this call do not depend on
            return f"s{j}" if j in done else "0.0"

        def expr(row: tuple[tuple[int, float], ...], name) -> str:
            if not row:
                return "0.0"
            parts = []
            for j, g in row:
                v = name(j)
                parts.append(v if g == 1.0 else f"-{v}" if g == -1.0 else f"{g!r}*{v}")
            return " + ".join(parts).replace("+ -", "- ")

        def state(a: int, b: int) -> str:  # a block's slice of the state (none: empty)
            return f"x[{a}:{b}]" if b > a else "()"

        def block_args(bi: int) -> str:
            _, rows = self._in_plans[bi]
            items = [expr(r, sig) for r in rows]
            return "(" + "".join(f"{e}, " for e in items) + ")"

        lines = ["def evaluate(t, x, u):"]
        if n_u:
            lines.append("    " + "".join(f"u{i}, " for i in range(n_u)) + "= u")
        first_call = len(lines)
        for ci, call in enumerate(self._calls):
            bi = call.block
            a, b = self._x_slices[bi]
            if compiled:
                env[f"f{ci}"], _, env[f"p{ci}"] = kernels[bi]
            else:
                env[f"f{ci}"], env[f"p{ci}"] = blocks[bi].outfcn, blocks[bi]._current_params
            # the outputs unpacked into their signals (those this call does not give: _)
            taken = dict(zip(call.out_local, call.out_global, strict=True))
            targets = "".join(f"s{taken[k]}, " if k in taken else "_, "
                              for k in range(blocks[bi].noutputs))
            time = "" if compiled else "t, "  # the compiled twins take no time
            lines.append(f"    {targets}= f{ci}({time}{state(a, b)}, {block_args(bi)}, p{ci})")
            done.update(taken.values())
        # system outputs read [block outputs, block inputs]
        in_rows = [r for bi in range(len(blocks)) for r in self._in_plans[bi][1]]

        def out_sig(j: int) -> str:
            return sig(j) if j < n_out else f"({expr(in_rows[j - n_out], sig)})"

        ys = [expr(r, out_sig) for r in self._y_plan[1]]
        if compiled:  # a tuple
            lines.append("    y = (" + "".join(f"{e}, " for e in ys) + ")")
        else:
            lines.append("    y = [" + ", ".join(ys) + "]")
        passes = lines[first_call:]  # the block calls and y: shared by evaluate and outputs
        kept, updates, parts = [], [], []
        if not compiled:
            lines.append("    xn = list(x)")
        for bi in self._stateful:
            a, b = self._x_slices[bi]
            kept.append(block_args(bi))
            if compiled:  # the next state: the stateful blocks' tuples in state order
                env[f"g{bi}"], env[f"q{bi}"] = kernels[bi][1], kernels[bi][2]
                parts.append((f"g{bi}(x[{a}:{b}], {block_args(bi)}, q{bi})",
                              f"g{bi}(x[{a}:{b}], k{bi}, q{bi})"))
                continue
            env[f"g{bi}"], env[f"q{bi}"] = blocks[bi].updfcn, blocks[bi]._current_params
            lines.append(f"    xn[{a}:{b}] = g{bi}(t, x[{a}:{b}], {block_args(bi)}, q{bi})")
            updates.append(f"    xn[{a}:{b}] = g{bi}(t, x[{a}:{b}], k{bi}, q{bi})")
        if compiled:
            lines.append("    xn = " + (" + ".join(w for w, _ in parts) or "()"))
            updates = ["    xn = " + (" + ".join(k for _, k in parts) or "()")]
        lines.append("    return y, xn")
        # the same pass in two parts: outputs (with the update's block inputs), then update
        lines.append("")
        lines.append("def outputs(t, x, u):")
        lines.extend(lines[1:first_call])
        lines.extend(passes)
        lines.append("    return y, (" + "".join(f"{k}, " for k in kept) + ")")
        lines.append("")
        lines.append("def update(t, x, kept):")
        if kept:
            lines.append("    " + "".join(f"k{bi}, " for bi in self._stateful) + "= kept")
        if not compiled:
            lines.append("    xn = list(x)")
        lines.extend(updates)
        lines.append("    return xn")
        if compiled:
            lines.extend(self._array_source([len(self._in_plans[bi][1])
                                             for bi in self._stateful], len(ys)))
        return "\n".join(lines) + "\n", env

    def _array_source(self, kept_sizes: list[int], n_y: int) -> list[str]:
        """The lines of the compiled pass's array functions (:meth:`compile_numba_arrays`):
        ``advance_arrays`` and ``outputs_arrays``, the passes of ``evaluate``, ``update`` and
        ``outputs`` over one buffer written in place (no tuple crosses into Python)."""
        n_u, n_x = self.sys.ninputs, self.sys.nstates
        o_ku, o_kept = n_x, n_x + n_u
        o_y = o_kept + sum(kept_sizes)

        def items(name: str, n: int, offset: int = 0) -> str:
            return "(" + "".join(f"{name}[{offset + i}], " for i in range(n)) + ")"

        def total(*parts: tuple[str, int, int]) -> str:
            terms = [f"{name}[{offset + i}]" for name, n, offset in parts for i in range(n)]
            return " + ".join(terms) or "0.0"

        same_u = "".join(f" and u[{i}] == b[{o_ku + i}]" for i in range(n_u))
        offsets = np.cumsum([o_kept, *kept_sizes])
        kept = "(" + "".join(
            "(" + "".join(f"b[{j}], " for j in range(int(a), int(c))) + "), "
            for a, c in pairwise(offsets)) + ")"
        outs = [f"b[{o_y + i}] = yt[{i}]" for i in range(n_y)]
        outs += [f"b[{int(offsets[k]) + i}] = kt[{k}][{i}]"
                 for k, size in enumerate(kept_sizes) for i in range(size)]
        outs += [f"b[{o_ku + i}] = u[{i}]" for i in range(n_u)]
        state = [f"b[{i}] = xt[{i}]" for i in range(n_x)]
        return [
            "",
            "def advance_arrays(k0, n, ts, t_out, hit, b, u):",
            "    ut = " + items("u", n_u),
            "    xt = " + items("b", n_x),
            f"    if hit{same_u}:",
            f"        xt = update(k0 * ts, xt, {kept})",
            "    else:",
            "        xt = evaluate(k0 * ts, xt, ut)[1]",
            "    for k in range(k0 + 1, k0 + n):",
            "        xt = evaluate(k * ts, xt, ut)[1]",
            "    yt, kt = outputs(t_out, xt, ut)",
            f"    total = {total(('ut', n_u, 0), ('xt', n_x, 0), ('yt', n_y, 0))}",
            "    if math.isfinite(total):  # else nothing written: the caller's state holds",
            *[f"        {ln}" for ln in state + outs],
            "    return total",
            "",
            "def outputs_arrays(t, hit, b, u, s):",
            f"    if hit{same_u}:",
            f"        total = {total(('u', n_u, 0), ('b', n_y, o_y))}",
            "    else:",
            "        ut = " + items("u", n_u),
            "        xt = " + items("b", n_x),
            "        yt, kt = outputs(t, xt, ut)",
            f"        total = {total(('ut', n_u, 0), ('yt', n_y, 0))}",
            "        if math.isfinite(total):",
            *[f"            {ln}" for ln in outs],
            f"    s[{o_y + n_y}] = 0.0",
            "    if math.isfinite(total):  # the next sample from here, if its input is ku",
            "        xt = " + items("b", n_x),
            "        ut = " + items("b", n_u, o_ku),
            f"        xt = update(t, xt, {kept})",
            "        yt, kt = outputs(t, xt, ut)",
            f"        spec = {total(('xt', n_x, 0), ('yt', n_y, 0))}",
            "        if math.isfinite(spec):",
            *[f"            {ln.replace('b[', 's[').replace('= u[', '= ut[')}"
              for ln in state + outs],
            f"            s[{o_y + n_y}] = 1.0",
            "    return total",
        ]


def _cache_folder() -> Path | None:
    """Where compiled passes are kept: ``$TRACKED_COSIM_CACHE/powertrain`` or the user cache's
    ``tracked-cosim/powertrain``; None unless it is a private folder of this user (the code
    there is imported: owned by this user, no symbolic link, mode 0700)."""
    root = os.environ.get("TRACKED_COSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "tracked-cosim")
    folder = Path(root) / "powertrain"
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        info = folder.lstat()
        if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode) or (
                info.st_uid != os.getuid()):
            return None
        if info.st_mode & 0o077:
            folder.chmod(0o700)
    except OSError:
        return None
    return folder


def _compiled_pass(name: str, source: str, env: dict[str, Any]
                   ) -> tuple[Any, Any, Any, tuple[Any, Any]]:
    """``evaluate``, ``outputs``, ``update`` and (``advance_arrays``, ``outputs_arrays``) of
    ``source`` (reading ``env``: the twins by name, the constants as arrays) compiled with
    numba, from a cached module when possible."""
    from numba import njit

    from . import kernels

    header = ["# A compiled power-train pass, written by powertrain.schedule.compile_numba",
              f"# for {name!r}; named by its hash, safe to delete.",
              "import math", "import numpy as np", "from numba import njit",
              "from powertrain import kernels", ""]
    named = {id(v): k for k, v in vars(kernels).items() if not k.startswith("_")}
    for key, value in env.items():
        if isinstance(value, np.ndarray):
            data = np.ascontiguousarray(value, dtype="<f8").tobytes().hex()  # exact, inf too
            header.append(f"{key} = np.frombuffer(bytes.fromhex({data!r}), dtype='<f8')")
        else:
            header.append(f"{key} = kernels.{named[id(value)]}")  # a block's out or upd
    text = "\n".join(header) + "\n\n" + source.replace("def ", "@njit(cache=True)\ndef ")
    folder = _cache_folder()
    if folder is not None:
        here = Path(kernels.__file__).parent
        twins = b"\0".join((here / f).read_bytes() for f in kernels.PASS_SOURCES)
        digest = hashlib.sha256(text.encode() + b"\0" + twins).hexdigest()[:20]
        path = folder / f"pass_{digest}.py"
        try:
            if not path.exists() or path.read_text() != text:  # new, or not what it says
                _log.warning("%s: compiling the power train's pass for this machine (once, "
                             "a few seconds)", name)
                tmp = folder / f".pass_{digest}.{os.getpid()}.tmp"
                tmp.write_text(text)
                os.replace(tmp, path)
            spec = importlib.util.spec_from_file_location(f"_powertrain_pass_{digest}", path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module  # numba's cache finds the module by its name
            spec.loader.exec_module(module)
            return (module.evaluate, module.outputs, module.update,
                    (module.advance_arrays, module.outputs_arrays))
        except OSError:
            pass
    _log.warning("%s: compiling the power train's pass (no private cache folder: at every "
                 "run, a few seconds)", name)
    namespace = {"math": math, **env}
    exec(compile(source, f"<compiled schedule {name}>", "exec"), namespace)
    for n in _PASS_FUNCTIONS:  # compiled in place: each reads the others from this namespace
        namespace[n] = njit(namespace[n])
    return (namespace["evaluate"], namespace["outputs"], namespace["update"],
            (namespace["advance_arrays"], namespace["outputs_arrays"]))


#: The functions of a compiled pass's module.
_PASS_FUNCTIONS = ("evaluate", "outputs", "update", "advance_arrays", "outputs_arrays")
