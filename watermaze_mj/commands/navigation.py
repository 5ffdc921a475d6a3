"""Navigator commands: collect transitions, train TD, train a deep-RL agent, evaluate a navigator.

Each takes ``--sim physics|kinematic`` (default physics) and ``--camera
rendered|analytic`` (default rendered), ``--som FILE.npz`` (a saved SOFM; when
absent a ``[sofm]`` map is trained from ``--seed`` and saved as ``DIR/som.npz``)
and ``--out DIR``, shows a progress bar, and writes its artifacts and a tidy
CSV of episodes (one row per pose). See docs/experiments.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from navigation import GraphNavigator, load_navigator

from .. import io
from .. import methods as registry
from ..errors import InputError
from ..experiments.navigators import Sources, navigator
from ..config import to_dict
from ..analysis.episodes import summarise, write_episodes_csv
from ..experiments.maps import check_sofm_file, load_sofm, sofm_provenance, train_sofm
from ..infra.pool import default_workers
from ..experiments.rl import OBSERVATION, RL_ALGOS, policy_provenance, require_sb3, train_rl
from ..resources import BYTES_PER_EPISODE, BYTES_PER_TRANSITION, check_memory
from ..experiments.training import (check_navigator_file, collect_transitions, evaluate, graph_of, load_transitions,
                                    navigator_provenance, oracle_navigator,
                                    save_transitions, train_td)
from . import (UsageError, backend_arguments, backends_of, input_file, load_cfg, nonneg_int, out_dir,
               pos_int)

def _paths(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the outputs (created)")
    p.add_argument("--som", type=Path, default=None, metavar="FILE.npz",
                   help="a saved SOFM (default: train a [sofm] map from --seed and save DIR/som.npz)")
    backend_arguments(p)
    p.add_argument("--workers", type=pos_int, default=None, metavar="K", help="processes (default: all cores)")


def _start(args) -> Path:
    """The output folder, once the input files are known to exist (named before anything is computed)."""
    for flag in ("som", "transitions", "load"):
        path = getattr(args, flag, None)
        if isinstance(path, Path):
            input_file(flag, path)
    return out_dir(args.out)


def _som(args, cfg, out: Path, needed: bool = True):
    """The SOFM of ``--som``, or a new ``[sofm]`` map saved in ``out``; None where it is not ``needed``
    (a navigator that reads no node) and no ``--som`` is given."""
    if args.som is None and not needed:
        return None
    if args.som is not None:
        som = load_sofm(args.som)
        check_sofm_file(str(args.som), som, cfg)
        return som
    som = train_sofm(cfg, args.seed, args.camera, workers=args.workers, progress=True)
    som.save(out / "som.npz", provenance=sofm_provenance(cfg, args.camera, seed=args.seed))
    print(f"wrote {out / 'som.npz'}: a {som.rows}x{som.cols} SOFM from {cfg.sofm.train_samples} "
          f"{args.camera} vectors (seed {args.seed})")
    return som


def _workers(args) -> int:
    return args.workers or default_workers()


def _write_json(path: Path, data: dict) -> None:
    io.write_json(path, data)
    print(f"wrote {path}")


def _run_info(args, cfg, seconds: float) -> dict:
    return {"seed": args.seed, "sim": args.sim, "camera": args.camera, "wall_s": round(seconds, 3),
            "som": str(args.som) if args.som else "som.npz", "config": to_dict(cfg)}


# --------------------------------------------------------------------------- collect


def _configure_collect(p: argparse.ArgumentParser) -> None:
    p.add_argument("--transitions", type=pos_int, required=True, metavar="N", help="transitions to record")
    _paths(p)


def cmd_collect(args) -> None:
    check_memory(f"collect --transitions {args.transitions}", args.transitions * BYTES_PER_TRANSITION)
    cfg, out = load_cfg(args), _start(args)
    som = _som(args, cfg, out)
    t0 = time.perf_counter()
    tr = collect_transitions(cfg, som, args.transitions, args.seed, backends_of(args), _workers(args), progress=True)
    seconds = time.perf_counter() - t0
    save_transitions(out / "transitions.npz", tr)
    print(f"wrote {out / 'transitions.npz'}: {len(tr)} transitions in {seconds:.1f} s")
    graph = graph_of(cfg, tr)
    graph.save(out / "graph.npz", provenance=navigator_provenance(cfg, som, backends_of(args)))
    print(f"wrote {out / 'graph.npz'}: the graph navigator of all {len(tr)} transitions")
    write_episodes_csv(out / "walks.csv", tr.segments())
    print(f"wrote {out / 'walks.csv'}")
    _write_json(out / "collect.json", {
        "transitions": len(tr), "platform_hits": int(tr.on_platform.sum()),
        "self_transitions": float((tr.nodes == tr.next_nodes).mean()), "avoided": float(tr.avoided.mean()),
        "reachable_fraction": graph.reachable_fraction(), **_run_info(args, cfg, seconds)})


# --------------------------------------------------------------------------- train-td


def _checkpoint_list(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative integers, got {text!r}") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected comma-separated non-negative integers, got {text!r}")
    return values


def _configure_train_td(p: argparse.ArgumentParser) -> None:
    p.add_argument("--moves", type=pos_int, required=True, metavar="N", help="training moves")
    p.add_argument("--checkpoints", type=_checkpoint_list, default=[], metavar="N,N,...",
                   help="also save the navigator after these many moves (each <= --moves)")
    _paths(p)


def cmd_train_td(args) -> None:
    check_memory(f"train-td --moves {args.moves}", args.moves * BYTES_PER_TRANSITION)
    cfg, out = load_cfg(args), _start(args)
    if any(c > args.moves for c in args.checkpoints):
        raise UsageError(f"--checkpoints must be <= --moves ({args.moves}), got {max(args.checkpoints)}")
    som = _som(args, cfg, out)
    episodes, t0 = [], time.perf_counter()
    snaps = train_td(cfg, som, args.moves, args.seed, backends_of(args), args.checkpoints,
                     on_episode=episodes.append, progress=True)
    seconds = time.perf_counter() - t0
    files = {}
    for moves, nav in snaps.items():
        nav.save(out / f"td-{moves}.npz", provenance=navigator_provenance(cfg, som, backends_of(args)))
        files[moves] = f"td-{moves}.npz"
        print(f"wrote {out / files[moves]}: TD after {moves} training moves")
    write_episodes_csv(out / "training.csv", episodes)
    print(f"wrote {out / 'training.csv'}: {len(episodes)} training episodes in {seconds:.1f} s")
    _write_json(out / "train-td.json", {
        "moves": args.moves, "checkpoints": files, "episodes": len(episodes),
        "platform_reached": int(sum(e.success for e in episodes)), **_run_info(args, cfg, seconds)})


# --------------------------------------------------------------------------- train-rl


def _configure_train_rl(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", choices=RL_ALGOS, required=True,
                   help="ppo or dqn (Stable-Baselines3 on the normalised 54-vector), ppo-node (PPO on the SOFM node)")
    p.add_argument("--steps", type=pos_int, required=True, metavar="N", help="training environment steps")
    p.add_argument("--checkpoints", type=_checkpoint_list, default=[], metavar="N,N,...",
                   help="also save the policy that took these steps (each <= --steps)")
    _paths(p)


def cmd_train_rl(args) -> None:
    require_sb3()
    cfg, out = load_cfg(args), _start(args)
    if any(c > args.steps for c in args.checkpoints):
        raise UsageError(f"--checkpoints must be <= --steps ({args.steps}), got {max(args.checkpoints)}")
    if OBSERVATION[args.algo] == "node":
        som = _som(args, cfg, out)
    elif args.som is not None:
        raise UsageError(f"--algo {args.algo} observes the panel heights, not the SOFM: it takes no --som")
    else:
        som = None
    t0 = time.perf_counter()
    snaps = train_rl(cfg, som, args.algo, args.steps, args.seed, backends_of(args), args.checkpoints, progress=True)
    seconds = time.perf_counter() - t0
    files = {}
    for n, nav in snaps.items():
        name = f"{args.algo}-{n}.npz"
        nav.save(out / name, provenance={**policy_provenance(cfg, args.algo, som, backends_of(args), n),
                                         "training": nav.training})
        files[n] = name
        print(f"wrote {out / name}: the {args.algo} policy that took step {n}")
    _write_json(out / "train-rl.json", {"algo": args.algo, "steps": args.steps, "checkpoints": files,
                                        "observation": OBSERVATION[args.algo], **_run_info(args, cfg, seconds),
                                        "som": str(args.som) if som is not None and args.som else
                                        ("som.npz" if som is not None else None)})


# --------------------------------------------------------------------------- evaluate


def _configure_evaluate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--navigator", type=navigator_arg, required=True, metavar="METHOD", help=navigator_help())
    p.add_argument("--episodes", type=pos_int, default=None, metavar="N",
                   help="test episodes (default [evaluation] episodes: 1000)")
    p.add_argument("--transitions", type=Path, default=None, metavar="FILE.npz",
                   help="graph, mdp, hybrid (a method learning from transitions): the file of `watermaze collect`")
    p.add_argument("--size", type=nonneg_int, default=None, metavar="N",
                   help="with --transitions: use the first N transitions of the file (default all)")
    p.add_argument("--load", type=Path, default=None, metavar="FILE.npz",
                   help="td, hybrid (its TD part), ppo, dqn, ppo-node (or graph): a saved navigator, e.g. "
                        "td-100000.npz of `watermaze train-td`, ppo-100000.npz of `watermaze train-rl`")
    _paths(p)


def navigator_arg(text: str) -> str:
    """argparse type: a registered method (watermaze_mj/methods.py) or ``module:Class``."""
    try:
        return registry.get(text.strip()).name if ":" not in text else registry.get(text.strip()).entry_point
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def navigator_help() -> str:
    return ("a registered method: " + ", ".join(registry.names(plugins=False)) + registry.plugin_note()
            + "; or a navigator class of your own as module:Class (docs/extending.md)")


_FILES = {"transitions": "--transitions FILE.npz (from `watermaze collect`)",
          "td": "--load FILE.npz (a TD checkpoint from `watermaze train-td`)",
          "sb3": "--load FILE.npz (from `watermaze train-rl`)",
          "own": "--load FILE.npz (a navigator it saved)"}


def check_files(args) -> registry.Method:
    """``--navigator``'s method, once its files are known to be the ones it is built from (its record's
    ``needs``: --transitions for random-walk transitions, --load for a checkpoint): checked before any
    map is trained."""
    m = registry.get(args.navigator)
    if m.name == "graph" and args.load is not None:  # a saved graph navigator instead of its transitions
        if args.transitions is not None:
            raise UsageError("--navigator graph takes --transitions FILE.npz or --load FILE.npz, not both")
        if args.size is not None:
            raise UsageError("--size goes with --navigator graph --transitions FILE.npz")
        return m
    given = {"transitions": args.transitions is not None, "load": args.load is not None}
    wanted = {"transitions": "transitions" in m.needs, "load": bool(set(m.needs) & {"td", "sb3", "own"})}
    for flag in ("transitions", "load"):
        if given[flag] and not wanted[flag]:
            takes = " and ".join(_FILES[n] for n in m.needs) or "no files"
            raise UsageError(f"--navigator {m.name} takes {takes}, not --{flag}")
    missing = [_FILES[n] for n in m.needs if not given["transitions" if n == "transitions" else "load"]]
    if missing:
        raise UsageError(f"--navigator {m.name} needs {' and '.join(missing)}")
    if args.size is not None and not wanted["transitions"]:
        raise UsageError(f"--size goes with --transitions FILE.npz (a navigator learning from transitions), "
                         f"not --navigator {m.name}")
    return m


def _navigator(args, cfg, som):
    """(navigator, training size or None) for ``--navigator`` (files checked by :func:`check_files`)."""
    m = check_files(args)
    if m.name == "graph" and args.load is not None:
        nav = GraphNavigator.load(args.load, expect_nodes=som.n_nodes)
        check_navigator_file(str(args.load), nav, som, cfg)
        return nav, nav.n_transitions
    sources = Sources(args.transitions, lambda n: args.load, lambda name, n: args.load, cfg)
    size = None
    if "transitions" in m.needs:
        size = len(sources.transitions(som)) if args.size is None else args.size
    nav = navigator(m, cfg, som, args.seed, size, sources)
    if args.load is not None:
        check_navigator_file(str(args.load), load_navigator(args.load) if m.name == "hybrid" else nav, som, cfg)
    if "sb3" in m.needs:
        size = (nav.provenance or {}).get("rl", {}).get("steps")
    return nav, size


def cmd_evaluate(args) -> None:
    if args.episodes is not None:
        check_memory(f"evaluate --episodes {args.episodes}", args.episodes * BYTES_PER_EPISODE)
    cfg, out = load_cfg(args), _start(args)
    som = _som(args, cfg, out, needed=check_files(args).reads_node)
    nav, size = _navigator(args, cfg, som)
    n = args.episodes or cfg.evaluation.episodes
    t0 = time.perf_counter()
    eps = evaluate(cfg, som, nav, n, args.seed, backends_of(args), _workers(args), progress=True)
    seconds = time.perf_counter() - t0
    kind = registry.get(args.navigator).name
    write_episodes_csv(out / f"episodes-{kind}.csv", eps)
    print(f"wrote {out / f'episodes-{kind}.csv'}")
    s = summarise(eps)
    _write_json(out / f"evaluate-{kind}.json", {"navigator": kind, "training_size": size,
                                               **s, **_run_info(args, cfg, seconds),
                                               "som": str(args.som) if args.som else ("som.npz" if som else None)})
    ci = "" if s["ci_low"] is None else f" (95% CI {s['ci_low']:.2f}..{s['ci_high']:.2f})"
    print(f"{kind}: {n} episodes, mean moves {s['mean_moves']:.2f}{ci}, "
          f"{s['success_rate']:.1%} reached the platform; {seconds:.1f} s")


