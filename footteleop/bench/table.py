"""Plain-text and markdown rendering of bench results (machine block, rows, goals)."""

from __future__ import annotations


def fmt(v, digits: int = 1) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return f"{v:,}"
    if isinstance(v, float):
        a = abs(v)
        if a != 0 and (a < 10 ** -digits or a >= 1e6):
            return f"{v:.3g}"
        return f"{v:,.{digits}f}"
    return str(v)


def verdict(met) -> str:
    return {True: "met", False: "NOT MET", None: "n/a"}[met]


def machine_lines(m: dict) -> list[str]:
    v = m.get("versions", {})
    env = ", ".join(f"{k}={val}" for k, val in m.get("env", {}).items())
    return [
        f"machine : {m.get('cpu')}, {m.get('cores')} cores ({m.get('cores_usable')} usable), "
        f"{m.get('os')}, load {m.get('loadavg')}",
        f"versions: python {m.get('python')}, " + ", ".join(f"{k} {x}" for k, x in v.items()),
        f"date    : {m.get('date')}; {env}",
    ]


def grid(header: list[str], body: list[list[str]]) -> list[str]:
    """A left-aligned text table."""
    widths = [max(len(str(r[i])) for r in [header, *body]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return [line(header), line(["-" * w for w in widths]), *map(line, body)]


def row_cells(name: str, row: dict) -> list[str]:
    """[name, median, p99, max, n, note] of one latency row (n/a and error rows say why)."""
    if "na" in row:
        return [name, "n/a", "", "", "", f"n/a ({row['na']})"]
    if "error" in row:
        return [name, "ERROR", "", "", "", row["error"]]
    if "median" in row:
        return [name, fmt(row["median"]), fmt(row["p99"]), fmt(row["max"]), fmt(row["n"]),
                row.get("note", "")]
    return [name, "", "", "", "", ", ".join(f"{k}={fmt(v, 2)}" for k, v in row.items()
                                            if not isinstance(v, (dict, list)))]


def markdown(header: list[str], body: list[list[str]]) -> list[str]:
    esc = lambda c: str(c).replace("|", "\\|")  # noqa: E731
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(esc(c) for c in r) + " |" for r in body)]


LATENCY_ORDER = ["floor_us", "cycle_us", "cycle_unpaced_us", "scene_cycle_us", "ik_us",
                 "peer_pink_us", "step_delay_ms", "rest_jitter", "hil_udp_us"]


def _pair_cells(name: str, row: dict, unit: str) -> list[str]:
    if "na" in row or "error" in row:
        return row_cells(name, row)
    if name == "step_delay_ms":
        note = (f"tool tip; at the command law output: ours {fmt(row.get('command_ours'), 0)}, paper "
                f"{fmt(row.get('command_paper'), 0)}; after Ruckig: ours {fmt(row.get('smoothed_ours'), 0)},"
                f" paper {fmt(row.get('smoothed_paper'), 0)}")
    else:
        note = (f"tip held still at the step target; at home (zero band): ours "
                f"{fmt(row.get('at_home_ours'), 2)}, paper {fmt(row.get('at_home_paper'), 2)}")
    return [name, f"ours {fmt(row.get('ours'), 1)}", f"paper {fmt(row.get('paper'), 1)}", "",
            "", f"{unit}; {note}"]


def latency_lines(result: dict) -> list[str]:
    rows = result["rows"]
    body = []
    for name in LATENCY_ORDER + [k for k in rows if k not in LATENCY_ORDER]:
        if name not in rows:
            continue
        row = rows[name]
        if name in ("step_delay_ms", "rest_jitter"):
            body.append(_pair_cells(name, row, row.get("unit", "ms" if name == "step_delay_ms" else "")))
        else:
            body.append(row_cells(name, row))
    out = [f"footteleop bench latency{' --quick' if result.get('quick') else ''}",
           *machine_lines(result["machine"]), "",
           *grid(["row", "median", "p99", "max", "n", "note"], body), "", "goals:"]
    for g in result["goals"]:
        detail = "" if g["met"] is None else f" ({fmt(g['value'], 2)} vs {fmt(g['limit'], 2)})"
        out.append(f"  {verdict(g['met']):8s} {g['text']}{detail}")
    return out


def _pm(v) -> str:
    return "-" if v is None else f"{v[0]:.0f} +- {v[1]:.0f}"


def accuracy_lines(result: dict) -> list[str]:
    out = [f"footteleop bench accuracy{' --quick' if result.get('quick') else ''}",
           *machine_lines(result["machine"]), "", "direction identification accuracy (%), mean +- sd over the cohort:"]
    d = result["direction"]
    paper = result["paper"]
    if "na" in d or "error" in d:
        out.append("  " + row_cells("accuracy", d)[-1])
        out.append("  paper: " + "; ".join(f"{m} " + ", ".join(f"set {s} {_pm(v)}" for s, v in sets.items())
                                          for m, sets in paper.items()))
    else:
        body = []
        for method, sets in d["methods"].items():
            for s, v in sets.items():
                body.append([method, s, f"{v['mean']:.1f} +- {v['sd']:.1f}", _pm(paper.get(method, {}).get(s)),
                             fmt(v.get("n_subjects"))])
        out += ["  " + x for x in grid(["method", "data set", "ours", "paper", "subjects"], body)]
    out += ["", "tracking over the replays (live pipeline):"]
    t = result["tracking"]
    if "na" in t or "error" in t:
        out.append("  " + row_cells("tracking", t)[-1])
    else:
        out += ["  " + x for x in grid(["quantity", "median", "p99", "max", "n"],
                                       [row_cells(k, t[k])[:5] for k in ("rcm_error_mm", "tip_error_mm")])]
        out.append(f"  joint-limit violations: {t['joint_limit_violations']} of {fmt(t['cycles'])} cycles "
                   f"(velocity-limit: {t['velocity_limit_violations']}); {t['subjects']} subject(s), "
                   f"{t['replay']}; paper: no robot, no figure")
    return out


def results_markdown(lat: dict, acc: dict) -> list[str]:
    """The README's results table (markdown), with the machine it was measured on."""
    m = lat["machine"]
    rows = lat["rows"]
    out = ["<!-- generated by `footteleop bench readme`; do not edit by hand -->",
           f"Measured on {m['cpu']} ({m['cores']} cores), Python {m['python']}, "
           f"Pinocchio {m['versions'].get('pinocchio')}, Ruckig {m['versions'].get('ruckig')}, "
           f"pin-pink {m['versions'].get('pin-pink')}, {m['date']}"
           + (" (--quick: indicative only)" if lat.get("quick") else "") + ".", ""]
    body = []
    for name in LATENCY_ORDER:
        r = rows.get(name, {"na": "not run"})
        if name in ("step_delay_ms", "rest_jitter") and "ours" in r:
            body.append([f"`{name}`", f"ours {fmt(r['ours'], 2)}", f"paper {fmt(r['paper'], 2)}", ""])
        else:
            c = row_cells(name, r)
            body.append([f"`{name}`", c[1], c[2], c[3] if "median" in r else c[5]])
    out += markdown(["latency", "median", "p99", "max"], body)
    out += ["", "| goal | measured | limit | |", "|---|---|---|---|"]
    for g in lat["goals"]:
        out.append(f"| {g['text']} | {fmt(g['value'], 2)} | {fmt(g['limit'], 2)} | {verdict(g['met'])} |")
    d = acc.get("direction", {})
    out += ["", "| direction accuracy (%) | data set | ours | paper |", "|---|---|---|---|"]
    if "methods" in d:
        for method, sets in d["methods"].items():
            for s, v in sets.items():
                out.append(f"| {method} | {s} | {v['mean']:.0f} +- {v['sd']:.0f} | "
                           f"{_pm(acc['paper'].get(method, {}).get(s))} |")
    else:
        out.append(f"| n/a | | {row_cells('', d)[-1]} | |")
    t = acc.get("tracking", {})
    if "na" not in t and "error" not in t and t:
        out += ["", "| tracking | median | p99 | max |", "|---|---|---|---|"]
        for k, v in t.items():
            if isinstance(v, dict) and "median" in v:
                out.append(f"| {k} | {fmt(v['median'], 3)} | {fmt(v['p99'], 3)} | {fmt(v['max'], 3)} |")
            elif not isinstance(v, dict):
                out.append(f"| {k} | {fmt(v, 3)} | | |")
    return out
