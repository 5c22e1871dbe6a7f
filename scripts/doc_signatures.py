#!/usr/bin/env python3
"""Lists the documented signatures of a crate's rustdoc HTML that show a biodivine-lib-bdd type.

The engine's BDDs are internal: no documented public signature of `uas-spec` (function,
method, field, variant, trait impl) may name `Bdd`, `BddVariable`, `BddVariableSet`,
`BddValuation`, ... Items marked `#[doc(hidden)]` have no page and are not checked.

Usage (from the repository root):
    cargo doc -p uas-spec --no-deps
    scripts/doc_signatures.py target/doc/uas_spec

Prints each offending signature with its page and exits with status 1 if there is one.
(Remove target/doc/uas_spec first if items were hidden since the last run: rustdoc does
not delete old pages.)
"""
import html
import pathlib
import re
import sys

BDD_TYPE = re.compile(r"\bBdd(Variable|VariableSet|Valuation|PartialValuation|Pointer|Node)?\b|biodivine")
SIGNATURE = re.compile(
    r'<(h3|h4) class="code-header">(.*?)</\1>'
    r'|<pre class="rust item-decl">(.*?)</pre>'
    r'|<span id="structfield\.[^"]*" class="structfield[^"]*">(.*?)</span>'
    r'|<section id="variant\.[^"]*"[^>]*>(.*?)</section>',
    re.S,
)


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = pathlib.Path(sys.argv[1])
    pages = sorted(root.rglob("*.html"))
    if not pages:
        print(f"{root}: no rustdoc pages", file=sys.stderr)
        return 2
    found = 0
    for page in pages:
        for m in SIGNATURE.finditer(page.read_text()):
            text = next(g for g in m.groups()[1:] if g)
            plain = " ".join(html.unescape(re.sub(r"<[^>]+>", "", text)).split())
            if BDD_TYPE.search(plain):
                found += 1
                print(f"{page.relative_to(root)}: {plain[:200]}")
    print(f"{len(pages)} pages, {found} signatures with a biodivine type")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
