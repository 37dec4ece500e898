"""``brdfkit info``: which Mitsuba variant and libLLVM brdfkit chose, and why."""

from __future__ import annotations


def configure(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print as JSON")


def run(args) -> int:
    import json

    from brdfkit.backend import info

    data = info()
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"variant  {data['variant']}")
    print(f"libLLVM  {data['libllvm']}")
    print(f"mitsuba  {data['mitsuba']}   drjit {data['drjit']}")
    print("why:")
    for line in data["why"]:
        print(f"  - {line}")
    return 0
