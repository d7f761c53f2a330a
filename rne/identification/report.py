"""``str(Identified)``: the estimate as a table, with what the data do and do not determine."""

from __future__ import annotations

import numpy as np

#: Base-parameter names longer than this are cut in the table (the full names: ``est.names``).
NAME_WIDTH = 44


def _cut(name, width=NAME_WIDTH):
    return name if len(name) <= width else name[:width - 3] + "..."


def _listing(names, limit=12):
    names = list(names)
    more = f", ... ({len(names) - limit} more)" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more


def report(est, threshold):
    """The text of ``str(est)``: header lines, one table row per base parameter, the unexcited parameters.

    ``threshold``: the condition number above which the data count as poorly excited.
    """
    src = est.source
    n = src.n
    b = len(est.values)
    out = [f"Identified {src.name or 'model'}: {n} joints, {est.samples} samples ({est.samples * n} equations), "
           f"{b} base parameters of {14 * n}"]
    weighting = {"none": "unweighted", "given": "weights given",
                 "joint": "weights 1 / sigma per joint (two steps)"}[est.weighting]
    if est.physical:
        s = est.solver or {}
        out.append(f"method: physically consistent least squares, {weighting} (every body's pseudo-inertia "
                   f"positive semi-definite; {s.get('solver', '?')}: {s.get('status', '?')}, "
                   f"{s.get('seconds', np.nan):.2g} s)")
    else:
        out.append(f"method: least squares, {weighting}")
    flag = f" -- above {threshold:g}: poorly excited, see the warning" if est.cond > threshold else ""
    out.append(f"condition number: {est.cond:.4g}{flag}")
    if est.physical:
        out.append(f"relative residual: {est.residual:.4e} (unconstrained least squares: "
                   f"{est.unconstrained_residual:.4e})")
    else:
        out.append(f"relative residual: {est.residual:.4e}")
    units = ["N" if p else "N m" for p in src.prismatic]
    out.append("rms residual per joint: " + ", ".join(f"{r:.3g} {u}" for r, u in zip(est.rms, units)))
    if est.fixed:
        out.append("not estimated (fixed): " + _listing(f"{k} = {v:g}" for k, v in est.fixed.items()))
    names = [_cut(x) for x in est.names]
    width = max(len("base parameter"), *(len(x) for x in names))
    head = f"{'k':>4}  {'base parameter':<{width}}  {'value':>12}  {'std':>10}  {'rel. std':>9}  unit"
    out += ["", head, "-" * len(head)]
    for k, (name, value, std, unit) in enumerate(zip(names, est.values, est.std, est.units)):
        rel = f"{100 * std / abs(value):8.3g}%" if value != 0 else "-"
        out.append(f"{k:>4}  {name:<{width}}  {value:>12.6g}  {std:>10.3g}  {rel:>9}  {unit}")
    out.append("")
    if est.base.unidentifiable:
        out.append("no effect on the torques (not identifiable): " + _listing(est.base.unidentifiable))
    folded = sorted(set(est.base.parameter_names) - {est.base.parameter_names[c] for c in est.base.columns}
                    - set(est.base.unidentifiable) - set(est.base.excluded) - set(est.fixed),
                    key=est.base.parameter_names.index)
    if folded:
        out.append("only in combinations (regrouped into the base parameters above): " + _listing(folded))
    weak = [est.names[k].split(" ")[0] for k in range(b) if est.std[k] >= abs(est.values[k])]
    if weak:
        out.append("not determined by these data (std >= |value|): " + _listing(weak))
    return "\n".join(out)
