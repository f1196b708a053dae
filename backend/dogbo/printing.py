"""An HTML page printed to PDF by a headless Chromium on this computer (``dogbo study report --out r.pdf``).

The report is one self-contained page, so the browser that shows it prints it: no PDF library to install, and the
PDF looks as the page does. Chromium is looked for as ``$CHROMIUM``, then ``chromium``, ``chromium-browser``,
``google-chrome`` on the PATH.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run", "--no-pdf-header-footer")


class NoBrowserError(RuntimeError):
    pass


def find_browser() -> str:
    for name in (os.environ.get("CHROMIUM"), *BROWSERS):
        if name and (path := shutil.which(name)):
            return path
    raise NoBrowserError("a PDF needs Chromium (set CHROMIUM to its path, or install it: apt-get install chromium); "
                    "or write the report as .html and print it from any browser")


def html_to_pdf(page: str, out: Path, timeout: float = 60.0) -> None:
    browser = find_browser()
    with tempfile.TemporaryDirectory(prefix="dogbo-print-") as tmp:
        source = Path(tmp) / "report.html"
        source.write_text(page, encoding="utf-8")
        target = Path(tmp) / "report.pdf"
        run = subprocess.run([browser, *FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}",
                              f"--print-to-pdf={target}", source.as_uri()],
                             capture_output=True, text=True, timeout=timeout, check=False)
        if not target.exists() or target.stat().st_size == 0:
            raise RuntimeError(f"{browser} printed no PDF (exit {run.returncode}): {run.stderr.strip()[-400:]}")
        shutil.copyfile(target, out)
