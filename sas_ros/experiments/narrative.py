"""The text of ``results/README.md``: tables, figures, and the comparison with the paper, from the numbers.

Every statement with a number is computed here from the finished runs; the paper is quoted only
for its qualitative claims, not for numbers.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from sas_ros.experiments.grid import METHODS, TASKS, TRANSFER, VocabSpec
from sas_ros.experiments.results import LABELS, Report
from sas_ros.experiments.archive import load_visits



PAPER_POINTER = ("The paper-scale grid (AntMaze with ~1M demonstrations per maze, millions of env steps, equal-compute "
                 "baselines, the diagnosis of its zeros and its first solved row) has its own report: "
                 "[paper.md](paper.md), written by `experiments report --grid paper`.")
"""The line under this report's heading that points at the paper grid's."""

def _img(path: Path, out: Path) -> str:
    rel = path.relative_to(out)
    return f"![{rel.stem}]({rel.as_posix()})"


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def _f(value: float | None, fmt: str = "{:.2f}") -> str:
    return "n/a" if value is None else fmt.format(value)


def _per(value: float | None, divisor: int) -> float | None:
    return None if value is None else value / divisor


def _comparison(rep: Report) -> str:
    lines = []
    upt = rep.grid[0].agent.updates_per_transition if rep.grid else 1
    for t in rep.main_tasks():
        geo = rep.geometry(t)
        success = {m: _mean(rep.finals(rep.runs("main", t.name, m))) for m in METHODS}
        coverage: dict[str, float | None] = {}
        updates: dict[str, float | None] = {}
        wall: dict[str, float | None] = {}
        for m in METHODS:
            done_runs = [r for r in rep.runs("main", t.name, m) if r.run_id in rep.results]
            cov = [geo.coverage(xy) for r in done_runs if (xy := load_visits(rep.out, r)) is not None]
            coverage[m] = _mean(cov)
            done = rep.done(done_runs)
            updates[m] = _mean([d["final"]["updates"] for d in done])
            wall[m] = _mean([d["train_wall_s"] for d in done])
        if all(v is None for v in success.values()):
            lines.append(f"- **{t.name}**: not run yet.")
            continue
        lines.append(f"- **{t.name}** ({t.budget:,} env steps per run): final deterministic success "
                     + ", ".join(f"{LABELS[m]} {_f(success[m])}" for m in METHODS) + ".")
        sas = [v for m, v in success.items() if m.startswith("sas-") and v is not None]
        base = [v for m, v in success.items() if not m.startswith("sas-") and v is not None]
        if base and max(base) == 0.0:
            lines.append("  - *Baselines never succeed*: **agrees** with the paper (SAC and SAC-discrete reach no "
                         "sparse reward).")
        elif base:
            lines.append(f"  - *Baselines never succeed*: **differs**: a baseline reached a mean of {max(base):.2f}. "
                         "These PointMaze tasks are far easier than the paper's AntMaze (a 2-DoF point mass whose "
                         "primitive actions move it directly), so a lucky seed can stumble on the goal.")
        if sas and max(sas) > 0.0:
            lines.append(f"  - *SaS reaches the sparse reward*: **agrees** (best SaS mean {max(sas):.2f}), at a "
                         "tiny fraction of the paper's budget.")
        elif sas:
            lengths = [st["length_mean"] for method in ("dist", "freq")
                       if (st := rep.vocab_stats(VocabSpec(t.name, method=method))) is not None]
            length = "/".join(f"{v:.0f}" for v in lengths) or "?"
            lines.append("  - *SaS reaches the sparse reward*: **not reproduced at this budget**: the final "
                         f"deterministic policy of no SaS seed reached the goal. With L≈{length}-step subwords "
                         f"(dist/freq) the budget of {t.budget:,} env steps is only "
                         f"{_f(_per(updates.get('sas-dist'), upt), '{:.0f}')}–{_f(_per(updates.get('sas-freq'), upt), '{:.0f}')} "
                         f"skill decisions ({upt} gradient updates each) per run; the paper trains for millions of "
                         "env steps.")
        cb = [c for m in ("sac-discrete", "sac") if (c := coverage[m]) is not None]
        for m in ("sas-freq", "sas-dist"):
            cs = coverage.get(m)
            if cs is None or not cb:
                continue
            verdict = ("**agrees**" if cs > max(cb) + 0.01 else "**no difference**" if abs(cs - max(cb)) <= 0.01  # noqa: PLR2004
                       else "**differs**")
            lines.append(f"  - *SaS explores more widely* (share of free maze cells visited in the first 25% of "
                         f"training): {LABELS[m]} {cs:.2f} vs SAC-discrete {_f(coverage['sac-discrete'])}, SAC "
                         f"{_f(coverage['sac'])}: {verdict}.")
        for method in ("dist", "freq"):
            dirs = rep.directions(VocabSpec(t.name, method=method))
            counts = [int(part[1:]) for part in dirs.split()] if dirs != "—" else []
            if counts and (sum(c > 0 for c in counts) < 3 or max(counts) >= 0.75 * sum(counts)):  # noqa: PLR2004
                lines.append(f"  - *SaS-{method} vocabulary is one-sided*: its skills push {dirs} (right/up/left/"
                             "down), so its exploration is limited by the vocabulary, not by the RL agent: a finding "
                             "about our Algorithm-1 build on these demonstrations (see the skill renders).")
        long_runs = [r for r in rep.runs("budget", t.name) if r.run_id in rep.results]
        for method in ("sas-dist", "sas-freq"):
            done = rep.done([r for r in long_runs if r.method == method])
            if done:
                lines.append(f"  - *{LABELS[method]} with {long_runs[0].task.budget:,} env steps* "
                             f"({len(done)} seed(s)): final success {_f(_mean([d['final']['success_rate'] for d in done]))} "
                             f"with {_f(_mean([d['final']['updates'] for d in done]), '{:.0f}')} gradient updates "
                             f"(SAC-discrete at {t.budget:,} steps: {_f(updates.get('sac-discrete'), '{:.0f}')}).")
        us, ub = updates.get("sas-dist"), updates.get("sac-discrete")
        ws = wall.get("sas-dist")
        if us is not None and ub:
            cheaper = [m for m in ("sac-discrete", "sac") if (w := wall[m]) is not None and ws is not None and ws < w]
            verdict = ("**agrees** in direction" if len(cheaper) == 2  # noqa: PLR2004 - both baselines
                       else f"**partly**: cheaper than {LABELS[cheaper[0]]} only" if cheaper else "**differs**")
            lines.append(f"  - *SaS costs far less compute*: SaS-dist made {us:.0f} gradient updates in "
                         f"{_f(ws, '{:.0f}')} s of training vs SAC-discrete {ub:.0f} updates "
                         f"({_f(wall['sac-discrete'], '{:.0f}')} s) and SB3 SAC {_f(updates['sac'], '{:.0f}')} "
                         f"updates ({_f(wall['sac'], '{:.0f}')} s): {verdict}; SaS makes {upt} updates per skill "
                         f"decision against {upt} per primitive step for SAC-discrete (Table 3), so a policy that "
                         "settles on short skills makes many more.")
    src, dst = TRANSFER
    transfer = {r.variant: _mean(rep.finals([x for x in rep.runs("transfer") if x.variant == r.variant]))
                for r in rep.runs("transfer")}
    if any(v is not None for v in transfer.values()):
        lines.append(f"- **Transfer** (Table 5 analog, {src} vocabulary for RL on {dst}): "
                     + ", ".join(f"{k}: {_f(v)}" for k, v in transfer.items())
                     + ". The paper reports that vocabularies transfer between mazes of the same robot; here "
                     "both success rates are measured at the same small budget, so compare them with each "
                     "other, not with the paper.")
    return "\n".join(lines) + "\n"


def narrative(rep: Report, *, grid_name: str, tables: dict[str, str], setup: str, heatmaps: list[Path],
              curves: list[Path], skills: list[Path], missing: dict[tuple[str, str], int]) -> str:
    out = rep.out
    n_done = len(rep.results)
    n_grid = len({r.run_id for r in rep.grid})
    agent = rep.grid[0].agent
    widths = set(agent.hidden)
    hidden = (f"{len(agent.hidden)} × {agent.hidden[0]}" if len(widths) == 1
              else " × ".join(str(h) for h in agent.hidden))
    finished = {(t.name, m): len([r for r in rep.runs("main", t.name, m) if r.run_id in rep.results])
                for t in rep.main_tasks() for m in METHODS}
    seeds = max(finished.values(), default=0)
    few = [f"{LABELS[m]} on {task} {n}" for (task, m), n in finished.items() if 0 < n < 5]  # noqa: PLR2004
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts: list[str] = [
        "# Subwords as Skills on this machine: results\n\n",
        f"Generated by `experiments run --out {out.name}` (`experiments report` rewrites this file from the "
        f"finished runs) on {now}: **{n_done} of the {n_grid} runs of the "
        f"{'quick' if grid_name == 'quick' else 'full 5-seed'} grid have finished**; the command ran the "
        f"`{grid_name}` grid. Every number "
        "below comes from those runs (`runs.csv` lists them one per row); nothing is typed in by hand.\n\n",
        f"{PAPER_POINTER}\n",
        "## What was run\n\n",
        setup,
        f"\nFinished runs add up to {sum(r['train_wall_s'] for r in rep.results.values()) / 60:.0f} minutes of "
        "training wall time (two runs at a time on 2 cores shared with other work; the command prints its "
        "own total runtime). Reproduce or extend with:\n\n"
        "```bash\n"
        "T=pointmaze-medium   # the main grid of one task (finished runs are skipped):\n"
        "nice -n 10 experiments run --out results --grid full --only \"${T}__*__${T}-dist__b20000__*\" \\\n"
        "    --only \"${T}__*__${T}-freq__b20000__*\" --only \"${T}__sac__*__b20000__*\"\n"
        "nice -n 10 experiments run --out results --grid full --only settings   # the settings table\n"
        "nice -n 10 experiments run --out results --grid full       # everything: 5 seeds, all tasks, all studies\n"
        "experiments report --out results                           # rewrite tables, figures, this file\n"
        "```\n",
        "\nThe reported score is the **final** deterministic success rate (the evaluation at the end of the "
        "budget, not the best one), over the evaluation episodes of each run, then mean ± std over seeds "
        "(population std). Vocabularies: k = 2 × DoF k-means primitives, N_max = 128, N_min = 16 unless a "
        "study varies them, built from the project's own diverse scripted-expert demonstrations "
        "(PointMaze-Medium: the bundled bag; PointMaze-Large: collected by the command, 300 episodes, noise "
        "σ 0.1). SAC-discrete acts over the k-means centroids of the SaS-dist vocabulary of its task.\n",
        "## Choosing the SAC-discrete settings\n\n",
        "With SAC-discrete's usual settings (target entropy 0.98 · log|V| after Christodoulou 2019, initial "
        "temperature 1, one update per transition, the library's defaults) neither SaS nor SAC-discrete "
        "learned these sparse mazes in an earlier 3-seed grid: a temperature tuned to keep the policy near "
        "uniform lets the entropy bonus outweigh a goal reward of 1 that is rarely seen, and one update per "
        "skill decision is only a few thousand updates at these budgets. The `settings` group varies only the "
        "target entropy, the initial temperature and the update ratio (H_max = log|V|, the entropy of the "
        "uniform policy), for SaS-freq on PointMaze-Medium; the grid uses the row marked "
        "\"the grid's\" for SaS and SAC-discrete alike (chosen on this group, so it favours no method; SB3 SAC "
        "keeps its own automatic temperature). The last row is the grid's settings with bfloat16 training matmuls "
        "(`matmul_dtype`, about 1.35× the float32 update rate on this CPU's AMX, docs/benchmarks.md): whether the "
        "faster precision learns as well:\n\n",
        tables["settings.md"],
        "\n## Table 1 analog: final success rate\n\n",
        tables["table1_success.md"],
        "\nTraining episodes that reached the goal at least once (the sparse reward was seen), summed over seeds, "
        "and how many seeds saw it:\n\n",
        tables["table1c_training_goal_hits.md"],
        "\n## Exploration (Figs. 4 and 5 analog)\n\n",
        "Share of the maze's free cells visited during the first 25% of each run's budget (mean ± std over "
        "seeds):\n\n",
        tables["table1b_coverage.md"],
        "\nState visitation over the same first 25% of training, seeds pooled per method (white circle: "
        "start, star: goal, grey: walls; log colour scale), then SaS-dist per seed:\n\n",
        "\n\n".join(_img(p, out) for p in heatmaps) + "\n",
        "\n## Learning curves\n\n",
        "\n\n".join(_img(p, out) for p in curves) + "\n",
        "\n## Table 2 analog: subword length\n\n",
        tables["table2_subword_length.md"],
        "\nSkill directions (PointMaze): how many of the skills push mostly right/up/left/down (the direction of "
        "the sum of their force actions). A vocabulary whose skills all push one way cannot leave a start "
        "corner whose exits lie the other way; compare with the exploration table.\n",
        "\n## Table 3 analog: compute\n\n",
        "Skill generation is the vocabulary build (k-means + merging + pruning) on one thread; the first "
        "build of a process also pays scikit-learn's warm-up. Inference is one deterministic policy call on "
        "one observation (CPU, one torch thread), averaged over 300 calls after training; per env step divides "
        "by the mean skill length. Wall times are on 2 shared cores with two runs in parallel.\n\n",
        tables["table3_compute.md"],
        "\n## Skills of each vocabulary (Fig. 3 analog)\n\n",
        "Each skill executed open loop from rest (o start, x end):\n\n",
        "\n\n".join(_img(p, out) for p in skills) + "\n",
        "\n## Ablations (Appendix A analog; SaS-dist on PointMaze-Medium)\n\n",
        tables["ablation.md"],
        "\n## Demonstration quantity (Appendix G analog)\n\n",
        tables["demo_quantity.md"],
        "\n## Transfer (Table 5 analog)\n\n",
        tables["transfer.md"],
        "\n## SaS with a longer budget at a comparable compute cost\n\n",
        f"The same {agent.updates_per_transition} updates per skill decision as SAC-discrete makes per primitive "
        "step mean SaS makes ~1/L as many gradient updates as SAC-discrete for the same env steps. The `budget` "
        "group gives SaS ten times the env steps; the table shows the updates each run actually made (a policy "
        "that settles on a vocabulary's short skills, e.g. its length-1 primitives, makes many more decisions "
        "than L suggests):\n\n",
        tables["budget.md"],
        "\n## Comparison with the paper\n\n",
        "The paper (Yunis et al., *Subwords as Skills*) trains for millions of env steps on sparse "
        "AntMaze, Kitchen and CoinRun and reports that SaS reaches the sparse rewards where SAC and SAC-discrete "
        "never do, explores much more widely, and needs far less compute for skill generation and inference "
        "than neural skill-learning methods. Here the budgets are tens of thousands of env steps on 2 shared "
        "CPU cores and the tasks run are " + ", ".join(t.name for t in rep.finished_tasks()) + " (PointMaze is "
        "the cheapest sparse task the project has); the numbers are therefore not comparable in level, only in "
        "direction:\n\n",
        _comparison(rep),
        "\nWhy the levels differ: (1) budgets are 2–3 orders of magnitude smaller than the paper's; (2) the "
        f"networks are {hidden} instead of the paper's 4 × 256, to fit the budget in time; (3) "
        + (f"at most {seeds} seed(s) per configuration instead of 5" if seeds < 5 else  # noqa: PLR2004
           "5 seeds per configuration as the paper" + (f", except {', '.join(few)} seeds" if few else ""))
        + "; (4) "
        "PointMaze is not in the paper's task list (its point mass is much easier to move than the ant, which "
        "helps the primitive baselines); (5) the demonstrations are our scripted experts, not D4RL's.\n",
        "\n## Not run (yet)\n\n",
    ]
    if grid_name == "quick":
        parts.append("This is the `--quick` smoke grid (tiny budgets, one seed): a check of the pipeline, not a "
                     "result.\n")
    elif missing:
        finished_tasks = {res["spec"]["task"]["name"] for res in rep.results.values()}
        absent = [name for name in TASKS if name not in finished_tasks]
        if absent:
            parts.append("**Tasks with no finished run at all: " + ", ".join(absent) + "** (too slow for the time "
                         "this grid had; their budgets are set in `sas_ros/experiments/grid.py`).\n\n")
        parts.append("These runs of the full grid (`experiments run --out results --grid full`, 5 seeds, all "
                     "four tasks incl. the AntMaze-Medium stretch task) have no result yet; the same command "
                     "runs them and skips everything above:\n\n")
        parts.append("| group | task / method / vocabulary | seeds missing |\n|---|---|---|\n")
        parts.extend(f"| {g} | {what} | {n} |\n" for (g, what), n in sorted(missing.items()))
    else:
        parts.append("Nothing: every run of the full grid has a result.\n")
    return "".join(parts)
