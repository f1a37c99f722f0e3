"""The numerical calls of a built model: its compiled CasADi functions evaluated
at one state or mapped over many (each compiled once and cached), through
their buffers (:mod:`mgtool.util.fastcall`)."""
from __future__ import annotations


import casadi as ca
import numpy as np

from ..util.fastcall import fast
from .params import ParameterSet

#: the 16-point Gauss-Legendre rule on [-1, 1] (nodes, weights) of the phases' mean stiffness
_GAUSS16 = np.polynomial.legendre.leggauss(16)


class CompiledCalls:
    """Evaluating a :class:`~mgtool.model.hybrid.HybridModel`'s compiled functions
    (a base of the model; it holds the functions)."""

    def outputs_fn(self, names) -> ca.Function:
        """The compiled function of the named model outputs only (cached per
        tuple of names): reading one output costs that output, not all."""
        names = tuple(names)
        cache = self.__dict__.setdefault("_outputs_fns", {})
        f = cache.get(names)
        if f is None:
            f = cache[names] = self._fn(f"outputs_{len(cache)}",
                                        ca.vertcat(*[self.output_exprs[n] for n in names]))
        return f

    def outputs_at(self, names, t, X, p, D, w_ref) -> np.ndarray:
        """The named outputs at many states (columns of ``X``, modes ``D``
        one per column or one for all): rows in the order of ``names``.  One
        mapped call, the map compiled once per size class (4, 8, 16, ...)."""
        return self.eval_mapped(self.outputs_fn(names), t, X, p.vector(), D, w_ref)

    def mapped(self, fn: ca.Function, k: int) -> ca.Function:
        """``fn`` mapped over ``k`` points, built once per function and size."""
        cache = self.__dict__.setdefault("_maps", {})
        key = (fn.name(), id(fn), int(k))
        F = cache.get(key)
        if F is None:
            F = cache[key] = (fn, fn.map(int(k)))  # fn kept alive: its id stays its own
        return F[1]

    def eval_mapped(self, fn: ca.Function, t, X, *args) -> np.ndarray:
        """``fn(t, x, *args)`` at many points (times ``t``, columns of ``X``;
        an argument with one column per point is mapped along, any other is
        shared) in one call, the map built once per size class (4, 8, 16,
        ...): rows the outputs, one column per point (``c`` columns per
        point for an output of ``c`` columns, such as a Jacobian)."""
        t = np.atleast_1d(np.asarray(t, float))
        k = len(t)
        size = 4
        while size < k:
            size *= 2
        F = self.mapped(fn, size)
        X = np.asarray(X, float)
        args = [np.asarray(a, float) for a in args]
        if size > k:
            t = np.concatenate((t, np.full(size - k, t[-1])))
            X = np.column_stack([X, np.repeat(X[:, -1:], size - k, axis=1)])
            args = [np.column_stack([a, np.repeat(a[:, -1:], size - k, axis=1)])
                    if a.ndim == 2 and a.shape[1] == k else a for a in args]
        return fast(F, self)(t[None, :], X, *args)[:, :k * fn.size2_out(0)]

    def output_function(self, exprs: dict[str, ca.SX]) -> ca.Function:
        """Compile extra output expressions of the model's symbols."""
        return self._fn("extra", ca.vertcat(*exprs.values()))

    def value(self, expr, p: ParameterSet) -> float:
        """Numeric value of a parameter expression (e.g. a mesh's tooth number).

        The expression is compiled once (cached by identity: the model's own
        expressions live as long as the model), so a call costs ~10 us, not
        a symbolic substitution."""
        if isinstance(expr, (int, float, np.integer, np.floating)):
            return float(expr)
        if not isinstance(expr, ca.SX):
            return float(ca.evalf(ca.substitute(ca.SX(expr), self._p, ca.DM(p.vector()))))
        cache = self.__dict__.setdefault("_value_fns", {})
        hit = cache.get(id(expr))
        if hit is None or hit[0] is not expr:
            hit = cache[id(expr)] = (expr, ca.Function("value", [self._p], [ca.SX(expr)]))
        return float(fast(hit[1], self)(p.vector())[0, 0])

    def eval_outputs(self, t, x, p, d, w_ref, names=None) -> dict[str, float]:
        """The model outputs (all, or ``names``) at one state."""
        if names is not None:
            names = tuple(names)
            v = fast(self.outputs_fn(names), self)(t, x, p.vector(), d, w_ref).ravel()
            return dict(zip(names, v))
        v = fast(self.f_out, self)(t, x, p.vector(), d, w_ref).ravel()
        return dict(zip(self.output_names, v))

    def eval_guards(self, t, x, p, d, w_ref):
        v = fast(self.f_guard, self)(t, x, p.vector(), d, w_ref).ravel()
        ng = v.size // 2
        return v[:ng], v[ng:]

    def phase_stiffness(self, p: ParameterSet, s) -> list[np.ndarray]:
        """The stiffness (N/m) of every phase of every mesh at the points
        ``s`` (fractions across each phase, in [0, 1]): one array ``(phases,
        len(s))`` per mesh, from the phases' laws (linear or a curve; the
        per-tooth terms of a pattern are not in it).  One mapped call, the
        function compiled once."""
        f = self.__dict__.get("_phase_k_fn")
        if f is None:
            q = ca.SX.sym("s")
            ex = [ph.stiffness(q) for m in self.meshes for ph in m.phases]
            f = self.__dict__["_phase_k_fn"] = ca.Function(
                "phase_stiffness", [q, self._p], [ca.vertcat(*ex) if ex else ca.SX(0, 1)])
        s = np.atleast_1d(np.asarray(s, float))
        maps = self.__dict__.setdefault("_phase_k_maps", {})
        if len(s) not in maps:
            maps[len(s)] = f.map(len(s))
        v = fast(maps[len(s)], self)(s[None, :], p.vector()).reshape(-1, len(s))
        out, i = [], 0
        for m in self.meshes:
            n = len(m.phases)
            out.append(v[i:i + n])
            i += n
        return out

    def phase_mean_stiffness(self, p: ParameterSet) -> list[np.ndarray]:
        """The mean stiffness (N/m) over each phase of every mesh (Gauss-
        Legendre, 16 points: exact for a linear phase, for a smooth curve to
        its smoothness)."""
        x, wts = _GAUSS16
        return [k @ (wts / 2) for k in self.phase_stiffness(p, 0.5 * (x + 1))]
