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

from navigation import GraphNavigator, PolicyNavigator, RandomNavigator, TDNavigator

from .. import io
from ..config import to_dict
from ..experiments.episodes import summarise, write_episodes_csv
from ..experiments.maps import check_sofm_file, load_sofm, sofm_provenance, train_sofm
from ..experiments.pool import default_workers
from ..experiments.rl import OBSERVATION, RL_ALGOS, policy_provenance, require_sb3, train_rl
from ..resources import BYTES_PER_EPISODE, BYTES_PER_TRANSITION, check_memory
from ..experiments.training import (check_navigator_file, collect_transitions, evaluate, graph_of, load_transitions,
                                    navigator_provenance, oracle_navigator,
                                    save_transitions, train_td)
from . import (UsageError, backend_arguments, backends_of, command, input_file, load_cfg, nonneg_int, out_dir,
               pos_int)

NAVIGATORS = ("graph", "td", *RL_ALGOS, "random", "oracle")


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


def _som(args, cfg, out: Path):
    """The SOFM of ``--som``, or a new ``[sofm]`` map saved in ``out``."""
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


@command("collect", "record transitions of random-action walks for the graph navigator (npz, CSV)",
         _configure_collect)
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


@command("train-td", "train the TD navigator on its own episodes (npz per checkpoint, CSV)", _configure_train_td)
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


@command("train-rl", "train a deep-RL agent (Stable-Baselines3: ppo, dqn, ppo-node; the [rl] extra); a numpy "
                     "policy per checkpoint", _configure_train_rl)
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
    p.add_argument("--navigator", choices=NAVIGATORS, required=True)
    p.add_argument("--episodes", type=pos_int, default=None, metavar="N",
                   help="test episodes (default [evaluation] episodes: 1000)")
    p.add_argument("--transitions", type=Path, default=None, metavar="FILE.npz",
                   help="graph: the transitions file of `watermaze collect`")
    p.add_argument("--size", type=nonneg_int, default=None, metavar="N",
                   help="graph: use the first N transitions of the file (default all)")
    p.add_argument("--load", type=Path, default=None, metavar="FILE.npz",
                   help="td, ppo, dqn, ppo-node (or graph): a saved navigator, e.g. td-100000.npz of "
                        "`watermaze train-td`, ppo-100000.npz of `watermaze train-rl`")
    _paths(p)


def _navigator(args, cfg, som):
    """(navigator, training size or None) for ``--navigator``."""
    kind = args.navigator
    if kind in ("random", "oracle"):
        if args.load or args.transitions:
            raise UsageError(f"--navigator {kind} takes neither --load nor --transitions")
        return (RandomNavigator(som.n_nodes) if kind == "random" else oracle_navigator(cfg)), None
    if kind == "graph" and args.transitions is not None:
        if args.load is not None:
            raise UsageError("--navigator graph takes --transitions FILE.npz or --load FILE.npz, not both")
        tr = load_transitions(args.transitions, som, cfg)
        size = len(tr) if args.size is None else args.size
        return graph_of(cfg, tr, size), size
    if args.load is None:
        need = "--transitions FILE.npz (from `watermaze collect`) or --load FILE.npz" if kind == "graph" \
            else "--load FILE.npz (from `watermaze train-rl`)" if kind in RL_ALGOS \
            else "--load FILE.npz (from `watermaze train-td`)"
        raise UsageError(f"--navigator {kind} needs {need}")
    if args.size is not None:
        raise UsageError("--size goes with --navigator graph --transitions FILE.npz")
    if kind in RL_ALGOS:
        nav = PolicyNavigator.load(args.load, expect_nodes=som.n_nodes if OBSERVATION[kind] == "node" else None)
        if nav.kind != kind:
            raise UsageError(f"--load {str(args.load)!r} holds a {nav.kind} policy (it observes {nav.observation}), "
                             f"not a {kind} one; use --navigator {nav.kind}")
        check_navigator_file(str(args.load), nav, som, cfg)
        return nav, (nav.provenance or {}).get("rl", {}).get("steps")
    cls = GraphNavigator if kind == "graph" else TDNavigator
    nav = cls.load(args.load, expect_nodes=som.n_nodes)
    check_navigator_file(str(args.load), nav, som, cfg)
    return nav, (nav.n_transitions if kind == "graph" else None)


@command("evaluate", "test a navigator (learning off) from uniformly random starts (CSV, JSON)", _configure_evaluate)
def cmd_evaluate(args) -> None:
    if args.episodes is not None:
        check_memory(f"evaluate --episodes {args.episodes}", args.episodes * BYTES_PER_EPISODE)
    cfg, out = load_cfg(args), _start(args)
    som = _som(args, cfg, out)
    nav, size = _navigator(args, cfg, som)
    n = args.episodes or cfg.evaluation.episodes
    t0 = time.perf_counter()
    eps = evaluate(cfg, som, nav, n, args.seed, backends_of(args), _workers(args), progress=True)
    seconds = time.perf_counter() - t0
    kind = args.navigator
    write_episodes_csv(out / f"episodes-{kind}.csv", eps)
    print(f"wrote {out / f'episodes-{kind}.csv'}")
    s = summarise(eps)
    _write_json(out / f"evaluate-{kind}.json", {"navigator": kind, "training_size": size,
                                               **s, **_run_info(args, cfg, seconds)})
    ci = "" if s["ci_low"] is None else f" (95% CI {s['ci_low']:.2f}..{s['ci_high']:.2f})"
    print(f"{kind}: {n} episodes, mean moves {s['mean_moves']:.2f}{ci}, "
          f"{s['success_rate']:.1%} reached the platform; {seconds:.1f} s")


