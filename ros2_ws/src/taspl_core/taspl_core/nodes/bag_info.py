"""bag_info: what a rosbag2 bag holds (topics, counts, duration), and recovery.

bag_info BAG [BAG ...]            like `ros2 bag info`
bag_info --recover DAMAGED OUT    rewrite a bag cut off by SIGKILL (no
                                  metadata.yaml, no MCAP summary) as OUT
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from taspl_core.bags.bag_io import BagError, bag_info, make_typestore, recover


def project_typestore():
    shares = []
    with contextlib.suppress(PackageNotFoundError):
        shares.append(Path(get_package_share_directory("taspl_msgs")))
    return make_typestore(shares)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="bag_info", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("bags", nargs="*", type=Path, help="bag folders to describe")
    parser.add_argument(
        "--recover", nargs=2, type=Path, metavar=("DAMAGED", "OUT"), help="recover a cut-off bag"
    )
    args = parser.parse_args(argv)
    if args.recover:
        damaged, out = args.recover
        try:
            info = recover(damaged, out, project_typestore())
        except (FileNotFoundError, FileExistsError) as exc:
            parser.exit(1, f"bag_info: {exc}\n")
        print(f"recovered {info.message_count} messages from {damaged} into {out}")
        print(info.format())
        return 0
    if not args.bags:
        parser.error("give at least one bag, or --recover DAMAGED OUT")
    for path in args.bags:
        try:
            print(bag_info(path).format())
        except BagError as exc:
            parser.exit(1, f"bag_info: {exc}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
