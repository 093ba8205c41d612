"""Check that VDC models a robot: compare VDC inverse dynamics with MuJoCo's mj_inverse.

Usage: python scripts/verify_model.py PATH.xml [--states N] [--seed S] [--site NAME] [--tol 1e-9] [--json]

PATH.xml is any MJCF serial chain of hinge joints on a fixed base. The chain and the true parameters are
read from the file (jointless bodies merged into their parent link, armature as motor inertia). Exits with
status 1 when the largest relative torque difference exceeds the tolerance, 2 when the model is not supported.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("xml", help="MJCF file of a serial hinge chain with a fixed base")
    parser.add_argument("--states", type=int, default=100, help="number of random states (default 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--site", default=None, help="end-effector site (default: last site on the last link)")
    parser.add_argument("--tol", type=float, default=1e-9, help="pass threshold on the relative error")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)

    import mujoco

    from controllers.mujoco_reader import chain_from_mujoco, max_rel_error_vs_mj_inverse

    try:
        model = mujoco.MjModel.from_xml_path(args.xml)
        chain = chain_from_mujoco(model, args.site)
        err = max_rel_error_vs_mj_inverse(model, n_states=args.states, seed=args.seed, ee_site=args.site)
    except (ValueError, OSError) as exc:
        msg = f"{args.xml}: {exc}"
        print(json.dumps({"error": msg}) if args.json else msg, file=sys.stdout if args.json else sys.stderr)
        return 2
    ok = err <= args.tol
    if args.json:
        print(
            json.dumps(
                {
                    "xml": args.xml,
                    "n_joints": chain.n,
                    "joints": list(chain.joint_names),
                    "states": args.states,
                    "max_rel_error": err,
                    "tol": args.tol,
                    "ok": ok,
                }
            )
        )
    else:
        print(f"{args.xml}: {chain.n} hinge joints ({', '.join(chain.joint_names)})")
        print(
            f"max relative |tau_VDC - tau_mj_inverse| over {args.states} random states: {err:.3e} "
            f"({'OK' if ok else 'FAIL'}, tolerance {args.tol:g})"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
