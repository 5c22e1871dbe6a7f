#!/usr/bin/env python3
"""Builds the structure-aware seed corpora of the fuzz targets into fuzz/seeds/<target>/.

Sources: examples/specs/*.gr1, /work/shared/specs/*.structuredslugs (or the directory given
as the first argument), the generated AMBA and GenBuf specs in both formats
(`uas-spec generate`), and every raw string literal of docs/*.md and uas-spec/tests/*.rs that
looks like a spec (contains `machine`/`monitor`, or a structuredslugs section header).
Also writes fuzz/all.dict, the union of the two dictionaries, for the targets that read
both formats.
"""
import hashlib
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FUZZ = ROOT / "fuzz"
SHARED = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/work/shared/specs")
CLI = ROOT / "target" / "release" / "uas-spec"

gr1, slugs = [], []
for p in sorted((ROOT / "examples" / "specs").glob("*.gr1")):
    gr1.append(p.read_text())
for p in sorted(SHARED.glob("*.structuredslugs")):
    slugs.append(p.read_text())
if CLI.exists():
    for fam, ns in (("amba", (1, 2, 3)), ("genbuf", (1, 2, 3))):
        for n in ns:
            for to, bucket in (("gr1", gr1), ("slugs", slugs)):
                out = subprocess.run(
                    [str(CLI), "generate", fam, str(n), "--to", to],
                    capture_output=True, text=True)
                if out.returncode == 0:
                    bucket.append(out.stdout)
else:
    print(f"warning: {CLI} missing; build it for the AMBA/GenBuf seeds", file=sys.stderr)

RAW = re.compile(r'r(#+)"(.*?)"\1', re.S)
STR = re.compile(r'"((?:[^"\\]|\\.)*)"', re.S)
sources = list((ROOT / "docs").glob("*.md")) + list((ROOT / "uas-spec" / "tests").glob("*.rs"))
for p in sorted(sources):
    t = p.read_text()
    lits = [m.group(2) for m in RAW.finditer(t)]
    lits += [bytes(m.group(1), "utf-8").decode("unicode_escape", "ignore")
             for m in STR.finditer(t) if "\\n" in m.group(1)]
    for s in lits:
        if "[INPUT]" in s or "[OUTPUT]" in s or "_TRANS]" in s:
            slugs.append(s)
        elif re.search(r"\b(machine|monitor)\b", s):
            # format!-style templates double their braces.
            gr1.append(s.replace("{{", "{").replace("}}", "}") if "{{" in s else s)


def write(target, items):
    d = FUZZ / "seeds" / target
    d.mkdir(parents=True, exist_ok=True)
    n = 0
    for s in items:
        data = s.encode()
        (d / hashlib.sha1(data).hexdigest()).write_bytes(data)
        n += 1
    return len(list(d.iterdir()))


small = lambda xs: [s for s in xs if len(s) <= 4096]
print("check_str", write("check_str", gr1))
print("slugs_import", write("slugs_import", slugs))
print("solve_small", write("solve_small", small(gr1) + small(slugs)))
print("print_roundtrip", write("print_roundtrip", gr1 + slugs))
(FUZZ / "all.dict").write_text((FUZZ / "gr1.dict").read_text() + (FUZZ / "slugs.dict").read_text())
