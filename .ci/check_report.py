#!/usr/bin/env python3
"""The campaign report (`host-sim report`) opened by a real browser and an HTML5 parser.

A small campaign (a sweep of FP, an optimisation of 120 evaluations (60 design points: enough for the sensitivity surface), 16 plant variants) is run
with `--runs`, the report written from the three runs files, then: html5lib (PyPI) parses it in
strict mode (any parse error fails); Debian's chromium-headless-shell loads it from file with
the network disabled, with its console logged, and dumps the rendered DOM: no console message
of level warning or error, every section (tendencies, optimum, sensitivity, robustness) and its
figures present in what the browser rendered.
"""
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ci_common import ROOT, check, finish

import html5lib




def run(*args, cwd):
    r = subprocess.run(list(args), cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(args)}: {r.stderr}")
    return r.stdout


def main():
    hs = ["cargo", "run", "--release", "-q", "--manifest-path", str(ROOT / "Cargo.toml"), "-p", "host-sim", "--"]
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        run(*hs, "sweep", "--shift", "D2D3", "--param", "FP", "--quiet", "--runs", "fp.jsonl", cwd=t)
        run(*hs, "optimize", "--shift", "D2D3", "--budget", "120", "--quiet", "--runs", "opt.jsonl", "--out", "best.toml", cwd=t)
        run(*hs, "robust", "--shift", "D2D3", "--samples", "16", "--quiet", "--runs", "rob.jsonl", cwd=t)
        print(run(*hs, "report", "fp.jsonl", "opt.jsonl", "rob.jsonl", "--out", "report.html", cwd=t).strip())
        page = (t / "report.html").read_text()
        parser = html5lib.HTMLParser(strict=True)
        try:
            parser.parse(page)
            errors = []
        except Exception as e:  # strict mode raises at the first parse error
            errors = [repr(e)]
        check(not errors, f"html5lib {html5lib.__version__} parses it in strict mode {errors[:1]}")
        browser = shutil.which("chromium-headless-shell") or shutil.which("chromium")
        if browser is None:
            check(False, "no headless browser installed (chromium-headless-shell from Debian)")
        else:
            version = subprocess.run([browser, "--version"], capture_output=True, text=True).stdout.strip()
            r = subprocess.run(
                [browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0",
                 "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>", "--dump-dom",
                 (t / "report.html").as_uri()],
                capture_output=True, text=True, timeout=120)
            dom = r.stdout
            console = [l for l in r.stderr.splitlines() if "CONSOLE" in l]
            check(r.returncode == 0 and "<h1>" in dom, f"{version or browser} loads the page (exit {r.returncode})")
            check(not console, f"no console messages {console[:2]}")
            for sec in ["sweeps", "optimum", "sensitivity", "robustness"]:
                check(f'<section id="{sec}">' in dom, f"the browser rendered the {sec} section")
            svgs = len(re.findall(r"<svg", dom))
            check(svgs >= 8, f"{svgs} figures (SVG) rendered")
    finish("report")


if __name__ == "__main__":
    main()
