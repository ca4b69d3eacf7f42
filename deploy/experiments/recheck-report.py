#!/usr/bin/python3
"""Recompute an experiment report's figures from its records, independently of hipode-experiment.

`hipode-experiment report` computes its statistics with common/stats (C++). This script computes
them again another way, from the committed records alone, and compares every figure it can with
the report's, to the report's printed precision:
- the scores tables (seeds, last, last-5 mean, best: mean and sd over seeds, seed by seed), from each
  record's evaluations rather than its summary (which is checked against them too);
- the paired differences (pairs, gain, the t interval, p, Holm's p, the verdict), with Student's t
  from its closed form for whole degrees of freedom (Abramowitz and Stegun 26.7.3-4) rather than
  the incomplete beta function;
- the bootstrap CIs against the exact bootstrap distribution of the mean (every resample of n
  pairs, weighted by its multinomial probability): a Monte Carlo percentile of --resamples draws
  lies within 5 standard errors of the exact quantile, or the check fails;
- the aggregates' point estimates (IQM, mean, probability of improvement) and which datasets and
  runs they pool; the goal's pooled gains and counts; the more seeds' cells and their differences.

    deploy/experiments/recheck-report.py deploy/experiments/evidence.yaml
    deploy/experiments/recheck-report.py deploy/experiments/diagnosis-hopper-medium.yaml --report /tmp/x/report.md

Exit 0 when every figure agrees, 1 when one does not (each named: section, row, column, both
values), 2 when the description, a record or the report cannot be read.
"""
import argparse
import itertools
import json
import math
import pathlib
import re
import sys

import numpy as np
import yaml

METRICS = ("last", "last_k_mean", "best")
K = 5  # the evaluations the summary's last-k mean averages


class Unreadable(Exception):
    pass


# ---- The experiment description --------------------------------------------------------------

class Experiment:
    def __init__(self, path: pathlib.Path):
        try:
            d = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as e:
            raise Unreadable(f"{path}: {e}")
        self.name = d["name"]
        self.results_dir = pathlib.Path(d.get("results_dir", "results")) / self.name
        self.datasets = list(d["datasets"])
        # (name, augmented) in the description's order, as the report lists them.
        self.conditions = [(name, bool(body) and ("augment" in body or "synthetic_from" in body))
                           for name, body in d["conditions"].items()]
        self.learners = [(name, body.get("datasets", self.datasets)) for name, body in d["learners"].items()]
        self.seeds = list(d["seeds"])
        self.holm_over_contrasts = d.get("holm_family") == "contrasts"
        more = d.get("more_seeds")
        self.more_seeds = list(more["seeds"]) if more else []
        self.more_conditions = list(more.get("conditions", [c for c, _ in self.conditions])) if more else []
        self.more_cells = [(c["learner"], c["dataset"]) for c in more["cells"]] if more else []
        self.goal = d.get("goal")
        self.real = next((c for c, augmented in self.conditions if not augmented), None)

    def contrasts(self):
        """Every augmented condition against real only, then hipode against every other augmented one."""
        out = [(c, self.real) for c, augmented in self.conditions if augmented and self.real]
        names = [c for c, _ in self.conditions]
        if "hipode" in names:
            out += [("hipode", c) for c, augmented in self.conditions if augmented and c != "hipode"]
        return out

    def planned(self, learner):
        return [d for d in self.datasets if d in dict(self.learners)[learner]]


# ---- Records ---------------------------------------------------------------------------------

def read_records(e: Experiment, results: pathlib.Path, problems: list):
    """{(dataset, learner, condition): {seed: summary recomputed from the evaluations}}, and every
    record whose own summary disagrees with its evaluations is a problem."""
    runs = {}
    for dataset in e.datasets:
        for learner, on in e.learners:
            if dataset not in on:
                continue
            for condition, _ in e.conditions:
                for path in sorted((results / dataset / learner / condition).glob("s*.json")):
                    try:
                        r = json.loads(path.read_text())
                        scores = [ev["score"] for ev in sorted(r["evaluations"], key=lambda ev: ev["step"])]
                        summary = r["summary"]
                        seed = int(r["seed"])
                    except (OSError, ValueError, KeyError, TypeError) as err:
                        raise Unreadable(f"{path}: not a learner record ({err!r})")
                    if not scores:
                        raise Unreadable(f"{path}: no evaluations")
                    if f"s{seed}.json" != path.name:
                        raise Unreadable(f"{path}: its seed is {seed}")
                    mine = {"last": scores[-1], "last_k_mean": float(np.mean(scores[-K:])), "best": max(scores)}
                    for m in METRICS:
                        if not math.isclose(mine[m], summary[m], rel_tol=1e-12, abs_tol=1e-12):
                            problems.append(f"{path}: summary.{m} is {summary[m]!r}, its evaluations give {mine[m]!r}")
                    runs.setdefault((dataset, learner, condition), {})[seed] = mine
    return runs


# ---- Statistics, written apart from common/stats ----------------------------------------------

def sample_std(x):
    return float(np.std(x, ddof=1)) if len(x) > 1 else 0.0


def t_central(t, dof):
    """P(|T| <= t), T Student t with a whole number of degrees of freedom (A&S 26.7.3, 26.7.4)."""
    theta = math.atan(abs(t) / math.sqrt(dof))
    s, c = math.sin(theta), math.cos(theta)
    if dof % 2 == 1:
        series, term = 0.0, c
        for k in range(0, (dof - 1) // 2):
            if k > 0:
                term *= (2 * k) / (2 * k + 1) * c * c
            series += term
        return 2 / math.pi * (theta + (s * series if dof > 1 else 0.0))
    series, term = 0.0, 1.0
    for k in range(0, dof // 2):
        if k > 0:
            term *= (2 * k - 1) / (2 * k) * c * c
        series += term
    return s * series


def t_critical(confidence, dof):
    lo, hi = 0.0, 1e6
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if t_central(mid, dof) < confidence else (lo, mid)
    return (lo + hi) / 2


def paired_t(differences, confidence):
    n = len(differences)
    mean, sd = float(np.mean(differences)), sample_std(differences)
    if sd == 0:
        return (0.0 if mean != 0 else 1.0), mean, mean
    t = mean / (sd / math.sqrt(n))
    half = t_critical(confidence, n - 1) * sd / math.sqrt(n)
    return 1 - t_central(t, n - 1), mean - half, mean + half


def holm(ps):
    order = sorted(range(len(ps)), key=lambda k: ps[k])
    out, running = [0.0] * len(ps), 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[k]))
        out[k] = running
    return out


_compositions = {}


def bootstrap_distribution(differences):
    """Every resample of the n differences (with replacement) as counts, its probability and mean."""
    n = len(differences)
    if n not in _compositions:
        counts = np.array([[b - a - 1 for a, b in zip((-1,) + bars, bars + (2 * n - 1,))]
                           for bars in itertools.combinations(range(2 * n - 1), n - 1)], dtype=np.int64)
        log_factorial = np.array([math.lgamma(k + 1) for k in range(n + 1)])
        log_weight = math.lgamma(n + 1) - log_factorial[counts].sum(axis=1) - n * math.log(n)
        _compositions[n] = (counts.astype(float), np.exp(log_weight))
    counts, weight = _compositions[n]
    means = counts @ np.asarray(differences, dtype=float) / n
    order = np.argsort(means, kind="stable")
    return means[order], weight[order]


def percentile_agrees(printed, decimals, means, weight, q, resamples):
    """Whether a Monte Carlo percentile at q of `resamples` bootstrap means, printed rounded to
    `decimals`, can be the exact distribution's (`means`, `weight`: bootstrap_distribution's), to
    5 standard errors of the empirical CDF."""
    cdf = np.cumsum(weight)
    slack = 5 * math.sqrt(q * (1 - q) / resamples) + 1 / resamples
    half = 0.5 * 10 ** -decimals + 1e-9
    below = float(weight[means < printed - half].sum())  # P(M < lowest value it can stand for)
    up_to = float(cdf[np.searchsorted(means, printed + half, side="right") - 1]) if means[0] <= printed + half else 0.0
    return below <= q + slack and up_to >= q - slack


def iqm(x):
    x = np.sort(np.asarray(x, dtype=float))
    cut = len(x) // 4
    return float(np.mean(x[cut:len(x) - cut]))


def probability_of_improvement(x_per_task, y_per_task):
    per_task = []
    for x, y in zip(x_per_task, y_per_task):
        wins = sum((a > b) + 0.5 * (a == b) for a in x for b in y)
        per_task.append(wins / (len(x) * len(y)))
    return float(np.mean(per_task))


# ---- The report ------------------------------------------------------------------------------

def sections(text):
    """{heading: its lines}, for every ## and ### heading."""
    out, current = {}, None
    for line in text.splitlines():
        if line.startswith("## ") or line.startswith("### "):
            current = line.lstrip("#").strip()
            out[current] = []
        elif current is not None:
            out[current].append(line)
    return out


def tables(lines):
    """The markdown tables among lines, each as a list of rows of cells (header and rule dropped)."""
    out, rows = [], None
    for line in lines + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip()[1:-1].split("|")]
            if rows is None:
                rows = []
            elif not all(re.fullmatch(r":?-+:?", c) for c in cells):
                rows.append(cells)
        elif rows is not None:
            out.append(rows)
            rows = None
    return out


NUMBER = r"[+-]?\d+(?:\.\d+)?"


def decimals_of(text):
    return len(text.split(".")[1]) if "." in text else 0


class Checker:
    def __init__(self, resamples, confidence):
        self.resamples, self.confidence = resamples, confidence
        self.checked, self.problems = 0, []

    def number(self, where, printed, value):
        """A printed number against a recomputed one, to the printed precision."""
        self.checked += 1
        if value is None:
            self.problems.append(f"{where}: printed {printed!r}, nothing to recompute it from")
            return
        if printed == "<0.001":
            ok = value < 0.001 + 1e-9
        elif re.fullmatch(NUMBER, printed):
            ok = abs(float(printed) - value) <= 0.5 * 10 ** -decimals_of(printed) + 1e-9
        else:
            ok = False
        if not ok:
            self.problems.append(f"{where}: printed {printed}, recomputed {value:.6g}")

    def text(self, where, printed, wanted):
        self.checked += 1
        if printed != wanted:
            self.problems.append(f"{where}: printed {printed!r}, recomputed {wanted!r}")

    def interval(self, where, printed, low, high):
        m = re.fullmatch(rf"\[({NUMBER}), ({NUMBER})\]", printed)
        if not m:
            self.text(where, printed, f"[{low:+.1f}, {high:+.1f}]")
            return
        self.number(where + " low", m.group(1), low)
        self.number(where + " high", m.group(2), high)

    def bootstrap(self, where, printed, differences):
        m = re.fullmatch(rf"\[({NUMBER}), ({NUMBER})\]", printed)
        if not m:
            self.text(where, printed, "[low, high]")
            return
        means, weight = bootstrap_distribution(differences)
        for text, q in ((m.group(1), (1 - self.confidence) / 2), (m.group(2), (1 + self.confidence) / 2)):
            self.checked += 1
            if not percentile_agrees(float(text), decimals_of(text), means, weight, q, self.resamples):
                exact = float(means[np.searchsorted(np.cumsum(weight), q)])
                self.problems.append(f"{where}: printed {text} as the {q:.3f} percentile of the bootstrap, "
                                     f"the exact one is {exact:+.3f}")

    def mean_sd(self, where, printed, values):
        if not values:
            self.text(where, printed, "")
            return
        parts = printed.split(" ± ")
        self.number(where + " mean", parts[0], float(np.mean(values)))
        if len(values) > 1:
            self.number(where + " sd", parts[1] if len(parts) == 2 else "", sample_std(values))
        else:
            self.text(where + " (one seed: no sd)", str(len(parts)), "1")


def check_scores(c: Checker, where, rows, conditions, cell_runs, real):
    """The tables of a dataset and learner: scores over seeds, then (once a run is in) the last-5
    mean seed by seed, a column per seed with a run, a row per condition and per augmented
    condition minus real only. `conditions`: (name, augmented) in the report's order."""
    seeds = sorted({s for runs in cell_runs.values() for s in runs})
    if len(rows) < (2 if seeds else 1):
        c.problems.append(f"{where}: {len(rows)} tables, expected the scores" + (" and the seed-by-seed table" if seeds else ""))
        return
    names = [n for n, _ in conditions]
    c.text(where + ": conditions", [r[0] for r in rows[0]], names)
    for r in rows[0]:
        runs = cell_runs.get(r[0], {})
        c.text(f"{where}, {r[0]}: seeds", r[1], str(len(runs)))
        for column, metric in zip(r[2:], METRICS):
            c.mean_sd(f"{where}, {r[0]}, {metric}", column, [runs[s][metric] for s in sorted(runs)])
    if not seeds:
        return
    differences = [f"{n} - {real}" for n, augmented in conditions if augmented] if real else []
    c.text(where + ": seed-by-seed rows", [r[0] for r in rows[1]], names + differences)
    for r in rows[1]:
        name = r[0]
        if " - " in name:
            treatment, control = name.split(" - ")
            t, k = cell_runs.get(treatment, {}), cell_runs.get(control, {})
            values = [t[s]["last_k_mean"] - k[s]["last_k_mean"] if s in t and s in k else None for s in seeds]
        else:
            runs = cell_runs.get(name, {})
            values = [runs[s]["last_k_mean"] if s in runs else None for s in seeds]
        if len(r) - 1 != len(values):
            c.problems.append(f"{where}, seed by seed, {name}: {len(r) - 1} seeds printed, {len(values)} have runs")
            continue
        for s, printed, v in zip(seeds, r[1:], values):
            if v is None:
                c.text(f"{where}, {name}, seed {s}", printed, "-")
            else:
                c.number(f"{where}, {name}, seed {s}", printed, v)


def comparisons(e, runs, learner_cells, contrasts, seeds_planned, family_of, confidence):
    """The report's paired rows, recomputed: one per (learner, contrast, dataset) with a pair."""
    rows = []
    for learner, datasets in learner_cells:
        for treatment, control in contrasts:
            family = []
            for dataset in datasets:
                t, k = runs.get((dataset, learner, treatment)), runs.get((dataset, learner, control))
                if not t or not k:
                    continue
                seeds = [s for s in sorted(t) if s in k]
                if not seeds:
                    continue
                d = [t[s]["last_k_mean"] - k[s]["last_k_mean"] for s in seeds]
                row = {"key": (learner, f"{treatment} - {control}", dataset), "differences": d, "p": None}
                if len(d) >= 2:
                    row["p"], row["t_low"], row["t_high"] = paired_t(d, confidence)
                    family.append(row)
                rows.append(row)
            if not e.holm_over_contrasts:
                adjusted = holm([r["p"] for r in family] + [1.0] * (family_of(learner) - len(family)))
                for r, p in zip(family, adjusted):
                    r["holm"] = p
    if e.holm_over_contrasts:
        for learner, _ in learner_cells:
            family = [r for r in rows if r["key"][0] == learner and r["p"] is not None]
            adjusted = holm([r["p"] for r in family] + [1.0] * (len(contrasts) * family_of(learner) - len(family)))
            for r, p in zip(family, adjusted):
                r["holm"] = p
    for r in rows:
        r["verdict"] = (f"interim: {len(r['differences'])} of {seeds_planned} seeds" if len(r["differences"]) < seeds_planned
                        else "" if r["p"] is None or r["holm"] >= 0.05
                        else "**gain**" if np.mean(r["differences"]) > 0 else "**loss**")
    return rows


def check_comparisons(c: Checker, where, table, mine):
    c.text(where + ": rows", [tuple(r[:3]) for r in table], [r["key"] for r in mine])
    by_key = {r["key"]: r for r in mine}
    for printed in table:
        r = by_key.get(tuple(printed[:3]))
        if r is None:
            continue
        name = f"{where}, {' '.join(printed[:3])}"
        d = r["differences"]
        c.text(name + ": pairs", printed[3], str(len(d)))
        c.number(name + ": gain", printed[4], float(np.mean(d)))
        c.bootstrap(name + ": CI", printed[5], d)
        if r["p"] is None:
            c.text(name + ": untested", printed[6:9], ["", "", ""])
        else:
            c.interval(name + ": t CI", printed[6], r["t_low"], r["t_high"])
            c.number(name + ": p", printed[7], r["p"])
            c.number(name + ": Holm p", printed[8], r["holm"])
        c.text(name + ": verdict", printed[9], r["verdict"])
    return by_key


def check_aggregates(c: Checker, e, runs, table):
    """IQM, mean and P(> real) of the conditions with runs on the most datasets."""
    printed = {(r[0], r[1]): r for r in table}
    wanted = []
    for learner, on in e.learners:
        names = [n for n, _ in e.conditions]
        planned = [d for d in e.datasets if d in on]
        with_runs = {n: sum(bool(runs.get((d, learner, n))) for d in planned) for n in names}
        most = max(with_runs.values())
        shown = [n for n in names if with_runs[n] == most]
        common = [d for d in planned if all(runs.get((d, learner, n)) for n in shown + ([e.real] if e.real else []))]
        if not common:
            continue
        for n, augmented in e.conditions:
            if n not in shown:
                continue
            wanted.append((learner, n))
            row = printed.get((learner, n))
            if row is None:
                continue
            x = [[v["last_k_mean"] for v in runs[(d, learner, n)].values()] for d in common]
            pooled = [v for per in x for v in per]
            name = f"Aggregates, {learner} {n}"
            c.text(name + ": datasets", row[2], str(len(common)))
            c.text(name + ": runs", row[3], str(len(pooled)))
            c.number(name + ": IQM", row[4].split(" ")[0], iqm(pooled))
            c.number(name + ": mean", row[5].split(" ")[0], float(np.mean(pooled)))
            if e.real and augmented:
                y = [[v["last_k_mean"] for v in runs[(d, learner, e.real)].values()] for d in common]
                c.number(name + ": P(> real)", row[6].split(" ")[0], probability_of_improvement(x, y))
    c.text("Aggregates: rows", list(printed), wanted)


def check_goal(c: Checker, e, table, paired):
    g = e.goal
    rows = {}
    for r in table:
        rows.setdefault(r[0], {})[r[1]] = r[3]
    for learner, _ in e.learners:
        got = rows.get(learner, {})
        contrast = f"{g['treatment']} - {g['control']}"
        mine = [paired[k] for k in paired if k[0] == learner and k[1] == contrast]
        if mine:
            pooled = float(np.mean([v for r in mine for v in r["differences"]]))
            c.number(f"Goal, {learner}: pooled {contrast}", got.get(f"{contrast}, pooled over datasets", "?").split(" ")[0],
                     pooled)
        above = got.get(f"datasets where the CI of {contrast} lies above 0", "")
        m = re.fullmatch(r"(\d+) of (\d+) \(t interval: (\d+)\)", above)
        t_above = sum(r["p"] is not None and r["t_low"] > 0 for r in mine)
        if m:
            c.text(f"Goal, {learner}: datasets with pairs", m.group(2), str(len(mine)))
            c.text(f"Goal, {learner}: t intervals above 0", m.group(3), str(t_above))
        else:
            c.text(f"Goal, {learner}: datasets above 0", above, f"N of {len(mine)} (t interval: {t_above})")
        losses = [r["key"][2] for r in mine if r["p"] is not None and r["holm"] < 0.05 and np.mean(r["differences"]) < 0]
        if g.get("no_significant_loss"):
            c.text(f"Goal, {learner}: significant losses", got.get("datasets with a significant loss (Holm p < 0.05)"),
                   ", ".join(losses) if losses else "none")
        for other in g.get("above", []):
            versus = [paired[k] for k in paired if k[0] == learner and k[1] == f"{g['treatment']} - {other}"]
            if versus:
                c.number(f"Goal, {learner}: pooled {g['treatment']} - {other}",
                         got.get(f"{g['treatment']} - {other}, pooled over datasets", "?").split(" ")[0],
                         float(np.mean([v for r in versus for v in r["differences"]])))


def recheck(e: Experiment, results: pathlib.Path, report: pathlib.Path, resamples: int, confidence: float):
    c = Checker(resamples, confidence)
    all_runs = read_records(e, results, c.problems)
    main = {k: {s: v for s, v in runs.items() if s in e.seeds} for k, runs in all_runs.items()}
    main = {k: v for k, v in main.items() if v}
    try:
        text = report.read_text()
    except OSError as err:
        raise Unreadable(f"{report}: {err}")
    parts = sections(text)
    names = [n for n, _ in e.conditions]

    def part(heading):
        if heading not in parts:
            c.problems.append(f"{report}: no section '{heading}'")
            return []
        return parts[heading]

    for dataset in e.datasets:
        for learner, on in e.learners:
            if dataset in on:
                cell = {n: main.get((dataset, learner, n), {}) for n in names}
                check_scores(c, f"Scores, {dataset}, {learner}", tables(part(f"{dataset}, {learner}")), e.conditions,
                             cell, e.real)

    paired_heading = next((h for h in parts if h.startswith("Paired differences")), "Paired differences")
    paired_tables = tables(part(paired_heading))
    mine = comparisons(e, main, [(l, e.planned(l)) for l, _ in e.learners], e.contrasts(), len(e.seeds),
                       lambda l: len(e.planned(l)), confidence)
    paired = check_comparisons(c, "Paired differences", paired_tables[0] if paired_tables else [], mine)

    aggregates_heading = next((h for h in parts if h.startswith("Aggregates")), "Aggregates")
    aggregate_tables = tables(part(aggregates_heading))
    check_aggregates(c, e, main, aggregate_tables[0] if aggregate_tables else [])

    if e.goal:
        goal_tables = tables(part("The goal, checked"))
        check_goal(c, e, goal_tables[0] if goal_tables else [], paired)

    if e.more_seeds:
        every_seed = e.seeds + e.more_seeds
        more = {k: v for k, v in all_runs.items() if k[2] in e.more_conditions and (k[1], k[0]) in e.more_cells}
        more_conditions = [(n, augmented) for n, augmented in e.conditions if n in e.more_conditions]
        for learner, dataset in e.more_cells:
            cell = {n: more.get((dataset, learner, n), {}) for n, _ in more_conditions}
            check_scores(c, f"More seeds, {dataset}, {learner}",
                         tables(part(f"{dataset}, {learner}, {len(every_seed)} seeds")), more_conditions, cell,
                         e.real if e.real in e.more_conditions else None)
        contrasts = [(t, k) for t, k in e.contrasts() if t in e.more_conditions and k in e.more_conditions]
        cells = [(l, [d for cl, d in e.more_cells if cl == l]) for l, _ in e.learners]
        mine = comparisons(e, more, cells, contrasts, len(every_seed),
                           lambda l: sum(cl == l for cl, _ in e.more_cells), confidence)
        last_cell = parts.get(f"{e.more_cells[-1][1]}, {e.more_cells[-1][0]}, {len(every_seed)} seeds", [])
        marker = next((k for k, line in enumerate(last_cell) if line.startswith("Paired differences over every seed")),
                      None)
        if marker is None:
            c.problems.append(f"{report}: no table 'Paired differences over every seed' after the more seeds' cells")
        more_tables = tables(last_cell[marker:]) if marker is not None else []
        check_comparisons(c, "More seeds, paired differences", more_tables[0] if more_tables else [], mine)
    return c


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("description", type=pathlib.Path, help="the experiment's YAML (deploy/experiments/)")
    parser.add_argument("--results", type=pathlib.Path,
                        help="its records (default: the description's results_dir, else results, /<experiment>)")
    parser.add_argument("--report", type=pathlib.Path, help="the report to check (default <results>/report.md)")
    parser.add_argument("--resamples", type=int, default=10000, help="the report's bootstrap resamples")
    parser.add_argument("--confidence", type=float, default=0.95, help="the report's confidence level")
    args = parser.parse_args()
    try:
        e = Experiment(args.description)
        results = args.results or e.results_dir
        report = args.report or results / "report.md"
        if not results.is_dir():
            raise Unreadable(f"{results}: no such folder (the records of experiment {e.name})")
        c = recheck(e, results, report, args.resamples, args.confidence)
    except Unreadable as err:
        print(f"recheck-report: {err}", file=sys.stderr)
        return 2
    for p in c.problems:
        print(p)
    print(f"{report}: {c.checked} figures recomputed from {results}/, "
          + ("all agree" if not c.problems else f"{len(c.problems)} disagree"))
    return 1 if c.problems else 0


if __name__ == "__main__":
    sys.exit(main())
