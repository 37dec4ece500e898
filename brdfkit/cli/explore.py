"""``brdfkit explore``: the BRDF plots, interactive in the browser (docs/explore.md).

Examples:

    brdfkit explore                                       # Blinn-Phong and GGX, as docs/plots.md
    brdfkit explore ggx:alpha=0.05 ggx:alpha=0.2 ggx:alpha=0.5
    brdfkit explore lambert --no-browser --port 8800

Each SPEC is a model as `brdfkit plot --compare` takes it (MODEL[:key=value,...]); each is shown
as it says, with its own defaults.  The page's state lives in its URL: copy it to share a view.
Ctrl-C stops the server.
"""

from __future__ import annotations

import argparse
import sys
from urllib.parse import urlencode

from brdfkit.errors import UserError
from brdfkit.params import parse_int

#: The port tried when --port is not given.
DEFAULT_PORT = 8765

#: --host values that listen on every interface → the address the page is opened (and printed) at.
WILDCARD_HOSTS = {"0.0.0.0": "127.0.0.1", "::": "::1"}


def configure(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = __doc__.split("\n\n", 1)[1]
    parser.add_argument("specs", nargs="*", metavar="SPEC",
                        help="models to show first, MODEL[:key=value,...] (default: blinn-phong:exponent=50 "
                             "and a GGX with the same weights)")
    parser.add_argument("--port", default=str(DEFAULT_PORT), metavar="N",
                        help=f"port to listen on (default {DEFAULT_PORT}; 0: any free port)")
    parser.add_argument("--host", default="127.0.0.1", metavar="H",
                        help="address to listen on (default 127.0.0.1: this machine only; another address "
                             "lets anyone who can reach it use the server)")
    parser.add_argument("--no-browser", action="store_true", help="do not open a browser; print the address")


def run(args: argparse.Namespace) -> int:
    from brdfkit.explore import server
    from brdfkit.explore import state as X

    try:
        port = parse_int("--port", args.port, 0, 65535)
    except ValueError as err:
        raise UserError(str(err)) from None
    query = urlencode([("m", s) for s in args.specs], safe=":,=")
    start = X.parse_query(query)  # every check up front: a bad SPEC is one line, nothing starts
    for i, text in enumerate(args.specs):
        if not text.strip():
            raise UserError(f"SPEC {i + 1}: expected MODEL[:key=value,...], got {text!r}")
    sockets = server.bind(args.host, port)
    bound = sockets[0].getsockname()[1]
    # A wildcard address (every interface) is not one a browser can open: the page is at this machine's own.
    browse = WILDCARD_HOSTS.get(args.host, args.host)
    host = f"[{browse}]" if ":" in browse else browse
    url = f"http://{host}:{bound}/?{start.query()}"
    if args.host not in server.LOCAL_HOSTS:
        print(f"brdfkit explore: warning: listening on {args.host}: anyone who can reach this machine on port "
              f"{bound} can use the explorer (the default, 127.0.0.1, is this machine only)", file=sys.stderr)
    server.warm_up()
    print(f"brdfkit explore: {url}  (Ctrl-C stops it)", flush=True)
    if not args.no_browser:
        import webbrowser

        webbrowser.open(url)
    try:
        server.serve(sockets)
    except KeyboardInterrupt:
        server.pool().shutdown(wait=False, cancel_futures=True)
        print("brdfkit explore: stopped", file=sys.stderr)
        return 0
    return 0
