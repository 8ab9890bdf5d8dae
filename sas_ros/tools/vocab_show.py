"""``vocab_show``: print a skill vocabulary file as a table.

Example::

    vocab_show vocab.json
    vocab_show vocab.json --actions     # also each skill's action sequence
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

import numpy as np

from sas_ros.errors import SasError
from sas_ros.skills import Vocabulary
from sas_ros.skills.paths import direction_counts


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vocab_show", description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path, help="vocabulary JSON written by vocab_builder or Vocabulary.save")
    parser.add_argument("--actions", action="store_true", help="print every skill's action sequence too")
    parser.add_argument("--width", type=int, default=40, help="characters of primitive ids shown per skill")
    return parser


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[: max(width - 3, 0)] + "..."


def format_table(vocab: Vocabulary, *, width: int = 40, actions: bool = False) -> str:
    """The vocabulary as a fixed-width text table, preceded by a summary."""
    stats = vocab.stats()
    cfg = vocab.config
    prov = vocab.provenance
    lines = [
        f"method {vocab.method}  k={vocab.k}  n_max={cfg.n_max}  n_min={cfg.n_min}  epsilon={cfg.epsilon:g}  "
        f"seed={cfg.seed}  merges={len(vocab.merges)}",
        f"skills {stats['n_skills']}  length {stats['length_mean']:.2f} +- {stats['length_std']:.2f}  "
        f"(max {stats['length_max']})  primitives kept {stats['n_primitives']}",
        f"source: {prov.get('episodes', '?')} episodes, {prov.get('transitions', '?')} transitions, "
        f"sha256 {str(prov.get('content_sha256', '?'))[:12]}",
    ]
    counts = direction_counts(vocab)
    if counts is not None:
        lines.append("directions (summed force of each skill): " + "  ".join(f"{a} {n}" for a, n in counts.items()))
    lines += [
        "",
        f"{'id':>4} {'token':>6} {'len':>4} {'count':>8} {'score':>11} {'|q|':>9}  primitive ids",
    ]
    for skill_id, skill in enumerate(vocab.skills):
        score = "-" if skill.score is None else f"{skill.score:.4g}"
        ids = " ".join(map(str, skill.primitive_ids))
        lines.append(
            f"{skill_id:>4} {skill.token_id:>6} {skill.length:>4} {skill.count:>8} {score:>11} "
            f"{float(np.linalg.norm(skill.q)):>9.4g}  {_clip(ids, width)}",
        )
        if actions:
            for step in skill.actions:
                lines.append("            " + " ".join(f"{v:+.3f}" for v in step))
    return "\n".join(lines)


def singular_cov_warning(vocab: Vocabulary) -> str | None:
    """One line when every SaS-dist merge after the first was scored with a singular Σ_q, else None.

    The file records no count of merged q vectors, but each merge adds exactly one (``merges``), in
    ``len(obs_dims)`` dimensions. Merge j (from 1) is scored with the covariance of the j - 1 q
    vectors merged before it (the identity for j = 1), whose rank is at most j - 2: singular for
    every j <= D + 1. In those directions only the ridge ε stands between the score and a division
    by zero, so ε, not the demonstrations, decides them.
    """
    merges, dims = len(vocab.merges), len(vocab.obs_dims)
    if vocab.method != "dist" or merges < 2 or merges > dims + 1:  # noqa: PLR2004 - the first merge uses I
        return None
    return (
        f"warning: SaS-dist's Σ_q was singular at all {merges - 1} merges after the first: {merges} merges, "
        f"each adding one merged q vector, in {dims} q dims (obs_dims), and the covariance of m vectors has rank "
        f"<= m - 1 < {dims}; so the epsilon={vocab.config.epsilon:g} ridge, not the demonstrations, decided "
        f"those Mahalanobis scores"
    )


def main(args: list[str] | None = None) -> int:
    """Print the table; 2 (one line on stderr) for a file that is not a vocabulary."""
    ns = build_parser().parse_args(args)
    try:
        vocab = Vocabulary.load(ns.path)
    except SasError as err:
        print(f"vocab_show: {err}", file=sys.stderr)  # noqa: T201
        return 2
    warning = singular_cov_warning(vocab)
    if warning is not None:
        print(f"vocab_show: {warning}", file=sys.stderr)  # noqa: T201
    try:
        print(format_table(vocab, width=ns.width, actions=ns.actions))  # noqa: T201
        sys.stdout.flush()
    except BrokenPipeError:
        # The reader stopped (`| head`): end quietly, and keep Python's exit-time flush off the pipe.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    return 0


if __name__ == "__main__":
    sys.exit(main())
