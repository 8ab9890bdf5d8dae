"""The finished runs of a grid, read back: tables (markdown + CSV) and figures (PNG) (:class:`Report`).

Nothing here trains: every number comes from the runs' ``result.json`` files, their progress
curves, recorded positions and the vocabularies' build statistics written by the runner, under runs/
or, where a run folder is gone, in the archive.
"""

from __future__ import annotations

import csv
import shutil
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.experiments.grid import METHODS, RunSpec, TaskSpec, VocabSpec, unique_runs
from sas_ros.experiments.geometry import MazeGeometry, Visits
from sas_ros.experiments.archive import load_visits
from sas_ros.errors import RunFileError
from sas_ros.experiments.layout import dedupe_curve, read_json, result_path, runs_dir, vocab_path
from sas_ros.experiments.runner import training_goal_hits
from sas_ros.sim.skill_render import render
from sas_ros.skills import Vocabulary
from sas_ros.skills.paths import direction_counts

LABELS = {"sas-dist": "SaS-dist", "sas-freq": "SaS-freq", "sac-discrete": "SAC-discrete", "sac": "SAC (SB3)"}
COLORS = {"sas-dist": "tab:blue", "sas-freq": "tab:orange", "sac-discrete": "tab:green", "sac": "tab:red"}
DPI = 80


def _load(out: Path, run: RunSpec) -> dict[str, Any] | None:
    path = result_path(out, run)
    if not path.exists():
        return None
    result = read_json(path)
    try:
        result["curve"] = dedupe_curve(result["curve"])
        result["final"] = result["curve"][-1]
    except (TypeError, KeyError, IndexError, AttributeError) as err:
        msg = f"{path}: not a run's result (no evaluation curve: {type(err).__name__} {err}); restore it from git"
        raise RunFileError(msg) from err
    return result


def _mean_std(values: list[float], fmt: str = "{:.2f}") -> str:
    if not values:
        return "not run"
    arr = np.asarray(values, dtype=np.float64)
    return f"{fmt.format(arr.mean())} ± {fmt.format(arr.std())} (n={len(arr)})"


RUN_KEY = ("group", "variant", "task", "method", "vocab", "seed", "budget")
"""The columns of runs.csv that name a run."""


def _run_key(run: RunSpec) -> tuple[object, ...]:
    return (run.group, run.variant, run.task.name, run.method, run.vocab.name if run.vocab else "", run.seed,
            run.task.budget)


def _table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table; a ``|`` inside a cell (log|V|) is escaped, so it stays in its column."""
    def line(cells: list[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), "|" + "---|" * len(header), *(line(row) for row in rows)]) + "\n"


def goal_hits(out: Path, run: RunSpec, result: dict[str, Any]) -> int:
    """Training episodes that reached the goal (stored by the runner; older results: from the buffer)."""
    if "train_goal_hits" not in result:
        result["train_goal_hits"] = training_goal_hits(runs_dir(out) / run.run_id, run.method)
    return int(result["train_goal_hits"])


# ---------------------------------------------------------------------------------------------
# The report

class Report:
    def __init__(self, grid: list[RunSpec], out: Path, grid_name: str) -> None:
        self.grid = grid
        self.out = out
        self.grid_name = grid_name
        self.figures = out / "figures"
        self.figures.mkdir(parents=True, exist_ok=True)
        self.results = {r.run_id: res for r in unique_runs(grid) if (res := _load(out, r)) is not None}
        self.written: list[Path] = []
        self._geometry: dict[str, MazeGeometry] = {}

    def geometry(self, task: TaskSpec) -> MazeGeometry:
        if task.name not in self._geometry:
            self._geometry[task.name] = MazeGeometry(task)
        return self._geometry[task.name]

    def runs(self, group: str, task: str | None = None, method: str | None = None,
             variant: str | None = None) -> list[RunSpec]:
        return [r for r in self.grid if r.group == group and (task is None or r.task.name == task)
                and (method is None or r.method == method) and (variant is None or r.variant == variant)]

    def finals(self, runs: list[RunSpec]) -> list[float]:
        return [self.results[r.run_id]["final"]["success_rate"] for r in runs if r.run_id in self.results]

    def done(self, runs: list[RunSpec]) -> list[dict[str, Any]]:
        return [self.results[r.run_id] for r in runs if r.run_id in self.results]

    def main_tasks(self) -> list[TaskSpec]:
        seen: dict[str, TaskSpec] = {}
        for r in self.grid:
            if r.group == "main":
                seen.setdefault(r.task.name, r.task)
        return list(seen.values())

    def finished_tasks(self) -> list[TaskSpec]:
        return [t for t in self.main_tasks() if any(r.run_id in self.results for r in self.runs("main", t.name))]

    def vocab_stats(self, vocab: VocabSpec) -> dict[str, Any] | None:
        path = vocab_path(self.out, vocab).with_suffix(".stats.json")
        return read_json(path) if path.exists() else None

    def save(self, fig: Any, name: str) -> Path:  # noqa: ANN401
        import matplotlib.pyplot as plt  # noqa: PLC0415

        path = self.figures / name
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        self.written.append(path)
        return path

    def write(self, name: str, text: str) -> Path:
        path = self.out / name
        path.write_text(text)
        self.written.append(path)
        return path

    # -- tables ---------------------------------------------------------------------------------

    def runs_lost(self) -> list[str]:
        """The finished runs the existing runs.csv lists that this report would drop: neither under runs/
        nor in the archive here (their machine is gone), one ``task/method/vocab/seed`` line each."""
        path = self.out / "runs.csv"
        if not path.exists():
            return []
        with path.open(newline="") as f:
            listed = {tuple(row[k] for k in RUN_KEY) for row in csv.DictReader(f)}
        found = {tuple(str(v) for v in _run_key(run)) for run in self.grid if run.run_id in self.results}
        return sorted("/".join(key[2:6]) for key in listed - found)

    def runs_csv(self) -> None:
        path = self.out / "runs.csv"
        fields = [*RUN_KEY, "final_success",
                  "final_mean_return", "updates", "episodes", "train_goal_hits", "train_wall_s", "inference_ms_per_decision",
                  "mean_skill_length", "coverage_first_part"]
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            for run in self.grid:
                res = self.results.get(run.run_id)
                if res is None:
                    continue
                xy = load_visits(self.out, run)
                writer.writerow({
                    "group": run.group, "variant": run.variant, "task": run.task.name, "method": run.method,
                    "vocab": run.vocab.name if run.vocab else "", "seed": run.seed, "budget": run.task.budget,
                    "final_success": res["final"]["success_rate"], "final_mean_return": res["final"]["mean_return"],
                    "updates": int(res["final"]["updates"]), "episodes": int(res["final"]["episodes"]),
                    "train_goal_hits": goal_hits(self.out, run, res),
                    "train_wall_s": round(res["train_wall_s"], 3),
                    "inference_ms_per_decision": round(res["inference_ms_per_decision"], 4),
                    "mean_skill_length": round(res["mean_skill_length"], 2),
                    "coverage_first_part": round(self.geometry(run.task).coverage(xy), 3) if xy is not None else "",
                })
        self.written.append(path)

    def table1(self) -> str:
        tasks = self.main_tasks()
        rows = [[LABELS[m]] + [_mean_std(self.finals(self.runs("main", t.name, m))) for t in tasks] for m in METHODS]
        return _table(["method"] + [f"{t.name} ({t.budget:,} steps)" for t in tasks], rows)

    def hits_table(self) -> str:
        tasks = self.main_tasks()
        rows = []
        for m in METHODS:
            row = [LABELS[m]]
            for t in tasks:
                runs = [r for r in self.runs("main", t.name, m) if r.run_id in self.results]
                hits = [goal_hits(self.out, r, self.results[r.run_id]) for r in runs]
                eps = [int(self.results[r.run_id]["final"]["episodes"]) for r in runs]
                row.append("not run" if not runs else
                           f"{sum(hits)} of {sum(eps)} episodes; {sum(h > 0 for h in hits)} of {len(runs)} seeds")
            rows.append(row)
        return _table(["method"] + [f"{t.name}" for t in tasks], rows)

    def coverage_table(self) -> str:
        tasks = self.main_tasks()
        rows = []
        for m in METHODS:
            row = [LABELS[m]]
            for t in tasks:
                values = [self.geometry(t).coverage(xy) for r in self.runs("main", t.name, m)
                          if r.run_id in self.results and (xy := load_visits(self.out, r)) is not None]
                row.append(_mean_std(values))
            rows.append(row)
        return _table(["method"] + [f"{t.name} (first {int(0.25 * t.budget):,} steps)" for t in tasks], rows)

    def directions(self, vocab: VocabSpec) -> str:
        """PointMaze: how many skills push mostly right/up/left/down (direction of the summed forces)."""
        path = vocab_path(self.out, vocab)
        counts = direction_counts(Vocabulary.load(path)) if path.exists() else None
        return "—" if counts is None else " ".join(f"{arrow}{n}" for arrow, n in counts.items())

    def table2(self) -> str:
        rows = []
        for t in self.main_tasks():
            row = [t.name]
            for method in ("dist", "freq"):
                spec = VocabSpec(t.name, method=method)
                stats = self.vocab_stats(spec)
                row.append("not built" if stats is None else
                           f"{stats['length_mean']:.1f} ± {stats['length_std']:.1f} ({stats['n_skills']} skills, "
                           f"max {stats['length_max']})")
                row.append(self.directions(spec))
            rows.append(row)
        return _table(["task", "SaS-dist subword length", "SaS-dist skill directions", "SaS-freq subword length",
                       "SaS-freq skill directions"], rows)

    def table3(self) -> str:
        rows = []
        for t in self.main_tasks():
            for m in METHODS:
                done = self.done(self.runs("main", t.name, m))
                if m.startswith("sas-"):
                    stats = self.vocab_stats(VocabSpec(t.name, method=m.removeprefix("sas-")))
                    gen = "—" if stats is None else f"{stats['build_seconds']:.2f} s"
                elif m == "sac-discrete":
                    stats = self.vocab_stats(VocabSpec(t.name, method="dist"))
                    gen = "—" if stats is None else f"{stats['stage_seconds']['kmeans']:.2f} s (k-means only)"
                else:
                    gen = "none"
                if not done:
                    rows.append([t.name, LABELS[m], gen, "not run", "not run", "not run", "not run"])
                    continue
                inf = [d["inference_ms_per_decision"] for d in done]
                per_step = [d["inference_ms_per_decision"] / d["mean_skill_length"] for d in done]
                rows.append([t.name, LABELS[m], gen, _mean_std(inf, "{:.3f}"), _mean_std(per_step, "{:.4f}"),
                             _mean_std([d["final"]["updates"] for d in done], "{:.0f}"),
                             _mean_std([d["train_wall_s"] for d in done], "{:.0f}")])
        return _table(["task", "method", "skill generation", "inference ms / decision", "inference ms / env step",
                       "gradient updates", "training wall s"], rows)

    def study_table(self, group: str) -> str:
        variants: dict[str, list[RunSpec]] = defaultdict(list)
        for r in self.runs(group):
            variants[r.variant if r.method == "sas-dist" else f"{r.variant} ({LABELS[r.method]})"].append(r)
        rows = []
        for variant, runs in variants.items():
            stats = self.vocab_stats(runs[0].vocab) if runs[0].vocab else None
            length = "—" if stats is None else f"{stats['length_mean']:.1f} ± {stats['length_std']:.1f}"
            n_demo = "—" if stats is None else f"{stats['episodes']} ep / {stats['transitions']:,} steps"
            cov = [self.geometry(r.task).coverage(xy) for r in runs
                   if r.run_id in self.results and (xy := load_visits(self.out, r)) is not None]
            rows.append([variant, runs[0].task.name, runs[0].vocab.name if runs[0].vocab else "", n_demo, length,
                         _mean_std(self.finals(runs)), _mean_std(cov)])
        return _table(["variant", "RL task", "vocabulary", "demonstrations", "subword length", "final success",
                       "coverage (first 25%)"], rows)

    def budget_table(self) -> str:
        """SaS at the long budget next to every method at the main budget, with the updates each made."""
        rows = []
        tasks = {r.task.name for r in self.runs("budget")}
        for t in [t for t in self.main_tasks() if t.name in tasks]:
            groups = [(m, self.runs("main", t.name, m)) for m in METHODS]
            groups += [(m, [r for r in self.runs("budget", t.name, m)]) for m in ("sas-dist", "sas-freq")]
            for m, runs in groups:
                if not runs:
                    continue
                done = [(r, self.results[r.run_id]) for r in runs if r.run_id in self.results]
                budget = f"{runs[0].task.budget:,}"
                if not done:
                    rows.append([t.name, LABELS[m], budget, "not run", "not run", "not run", "not run"])
                    continue
                rows.append([t.name, LABELS[m], budget,
                             _mean_std([d["final"]["updates"] for _, d in done], "{:.0f}"),
                             _mean_std([d["train_wall_s"] for _, d in done], "{:.0f}"),
                             _mean_std([d["final"]["success_rate"] for _, d in done]),
                             str(sum(goal_hits(self.out, r, d) for r, d in done))])
        return _table(["task", "method", "budget (env steps)", "gradient updates", "training wall s",
                       "final success", "training goal hits (all seeds)"], rows)

    # -- figures --------------------------------------------------------------------------------

    def heatmaps(self) -> list[Path]:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415

        paths = []
        for t in self.finished_tasks():
            geo = self.geometry(t)
            fig, axes = plt.subplots(1, len(METHODS), figsize=(3.2 * len(METHODS), 3.0), squeeze=False)
            for ax, m in zip(axes[0], METHODS):
                runs = [r for r in self.runs("main", t.name, m) if r.run_id in self.results]
                parts = [xy for r in runs if (xy := load_visits(self.out, r)) is not None]
                geo.draw(ax, Visits.pooled(parts), f"{LABELS[m]} ({len(parts)} seeds)")
            fig.suptitle(f"{t.name}: state visitation, first {int(0.25 * t.budget):,} env steps, "
                         "seeds pooled (log density)", fontsize=10)
            fig.tight_layout()
            paths.append(self.save(fig, f"heatmap_{t.name}.png"))
            runs = [r for r in self.runs("main", t.name, "sas-dist") if r.run_id in self.results]
            if runs:
                fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.0), squeeze=False)
                for ax, r in zip(axes[0], runs):
                    geo.draw(ax, load_visits(self.out, r), f"SaS-dist seed {r.seed}")
                fig.suptitle(f"{t.name}: SaS-dist per seed, first {int(0.25 * t.budget):,} env steps", fontsize=10)
                fig.tight_layout()
                paths.append(self.save(fig, f"heatmap_{t.name}_sas-dist_seeds.png"))
        return paths

    def curves(self) -> list[Path]:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415

        paths = []
        for t in self.finished_tasks():
            fig, ax = plt.subplots(figsize=(5.5, 3.5))
            for m in METHODS:
                done = self.done(self.runs("main", t.name, m))
                if not done:
                    continue
                steps = np.asarray([row["step"] for row in done[0]["curve"]])
                n = min(len(d["curve"]) for d in done)
                values = np.asarray([[row["success_rate"] for row in d["curve"][:n]] for d in done])
                mean, std = values.mean(axis=0), values.std(axis=0)
                ax.plot(steps[:n], mean, color=COLORS[m], label=f"{LABELS[m]} (n={len(done)})")
                ax.fill_between(steps[:n], np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1), color=COLORS[m],
                                alpha=0.2)
            ax.set_xlabel("primitive env steps")
            ax.set_ylabel("deterministic success rate")
            ax.set_ylim(-0.05, 1.05)
            ax.set_title(f"{t.name}: mean ± std over seeds", fontsize=10)
            ax.legend(fontsize=8)
            fig.tight_layout()
            paths.append(self.save(fig, f"curve_{t.name}.png"))
        return paths

    def skill_renders(self) -> list[Path]:
        paths = []
        for t in self.main_tasks():
            for method in ("dist", "freq"):
                spec = VocabSpec(t.name, method=method)
                path = self.skill_render(spec, t.env_id, f"skills_{spec.name}.png")
                if path is not None:
                    paths.append(path)
        return paths

    def skill_render(self, spec: VocabSpec, env_id: str, name: str) -> Path | None:
        """``figures/<name>``: every skill of the built vocabulary ``spec`` executed open loop from rest
        (vocab_render's overview, drawn once per vocabulary); None while it is not built."""
        src = vocab_path(self.out, spec)
        if not src.exists():
            return None
        work = runs_dir(self.out) / "renders" / spec.name
        overview = work / "overview.png"
        if not overview.exists():
            render(Vocabulary.load(src), work, env_id=env_id)
        target = self.figures / name
        shutil.copyfile(overview, target)
        self.written.append(target)
        return target
