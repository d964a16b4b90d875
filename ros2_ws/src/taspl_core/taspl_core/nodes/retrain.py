"""retrain: bags of a teaching run -> pi_o and/or f -> checkpoints the learner loads.

    retrain BAG [BAG ...] --task car_balance --which both --out checkpoints/retrained

The bags must hold /taspl/state, and /taspl/correction_applied for pi_o, or
/taspl/step and /taspl/status for f (the recorder captures all of them).
Network sizes and learning rates come from the learner's parameter files
(config/learner.yaml, config/learner_<task>.yaml), so a retrained model is
the one the learner would have built.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from taspl_core.bags.retraining import check_topics, extract, retrain
from taspl_core.graph.learner_setup import learner_agent
from taspl_core.method.agent import IIDMS
from taspl_core.nodes.bag_info import project_typestore
from taspl_core.nodes.node_main import single_threaded_math
from taspl_core.robot.step_gate import ControllerSettings
from taspl_core.robot.steps import checked_action


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="retrain", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("bags", nargs="+", type=Path, help="bag folders of teaching runs")
    parser.add_argument("--task", required=True, help="task the bags were recorded in")
    parser.add_argument("--variant", default="nominal", help="variant the bags were recorded in")
    parser.add_argument(
        "--which",
        choices=("policy", "dynamics", "both"),
        default="both",
        help="the models to retrain: pi_o, f or both (both are refused before either is "
        "fitted where one cannot be)",
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="folder for policy.pt / dynamics.pt"
    )
    parser.add_argument("--policy-updates", type=int, default=3000, help="batch updates of pi_o")
    parser.add_argument("--fdm-updates", type=int, default=5000, help="batch updates of f")
    parser.add_argument(
        "--iidm",
        choices=IIDMS,
        help="the IIDM the models are for (default: the learner's parameter files'); cem "
        "learns f over the task's continuous steps, from bags of either kind of step",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    single_threaded_math()
    try:
        overrides = {} if args.iidm is None else {"iidm": args.iidm}
        agent, task = learner_agent(args.task, args.variant, args.seed, overrides)
        check_topics(args.bags, args.which)
        tolerance = ControllerSettings().delta_tolerance_m  # the controller's own check
        step_action = checked_action(task, agent.spec.continuous, tolerance)
        data = extract(args.bags, agent, project_typestore(), step_action)
        result = retrain(agent, data, args.which, args.policy_updates, args.fdm_updates)
    except (ValueError, FileNotFoundError) as exc:
        parser.exit(1, f"retrain: {exc}\n")
    saved = agent.save(args.out, args.which)
    summary = ", ".join(
        f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in result.items()
    )
    print(f"retrained from {len(args.bags)} bag(s): {summary}")
    print("wrote " + ", ".join(str(p) for p in saved))
    return 0


if __name__ == "__main__":
    sys.exit(main())
