"""Check a Snakemake report in a real headless browser: it loads and shows every figure.

    python .ci/check_report.py results/report.html [--chromium chromium]

The report is one HTML file whose JavaScript (React) builds the page from
data embedded in it; the figures are not in the page until a user opens
"Results". So the check loads a copy of the report with a short script added
that does what a user does: click "Results", then each result's view button,
and wait until the browser has decoded the image shown. Chromium runs it
headless (--dump-dom) and prints the page as it then is; this script reads the
results table and the images' decoded sizes from that DOM. It fails, naming
them, if a figure of the workflow (granpipe.workflow.FIGURES) is missing from
the table or its image does not decode.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

from granpipe.workflow import FIGURES

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  # timers run in virtual time, so the clicks below take no wall time
                  "--virtual-time-budget=60000"]

# Added before </body>. Writes {result path: width of its decoded image (0: none)} into #granpipe-check.
USER = """<script>
window.addEventListener("load", function () {
  const wait = (ms) => new Promise((done) => setTimeout(done, ms));
  const report = {};
  async function visit() {
    await wait(1000);
    const results = [...document.querySelectorAll("#app a")].find((a) => a.textContent.trim() === "Results");
    if (!results) return;
    results.click();
    await wait(1000);
    for (const row of document.querySelectorAll("#app table tbody tr")) {
      const path = row.querySelector("td").textContent.trim();
      const view = row.querySelector("a[iconname='eye']");
      report[path] = 0;
      if (!view) continue;
      view.click();
      await wait(500);
      const name = path.split("/").pop();  // the data URI of a result names its file
      const img = document.querySelector(`#app img[src*="filename=${name};"]`);
      for (let tries = 0; img && tries < 20 && !(img.complete && img.naturalWidth); tries++) await wait(250);
      report[path] = img && img.complete ? img.naturalWidth : 0;
    }
  }
  visit().finally(() => {
    const out = document.createElement("pre");
    out.id = "granpipe-check";
    out.textContent = JSON.stringify(report);
    document.body.appendChild(out);
  });
});
</script>"""


class Page(HTMLParser):
    """The results table's first cells and the check's JSON, outside scripts."""

    def __init__(self):
        super().__init__()
        self.in_script = self.in_cell = self.in_check = False
        self.cells: list[str] = []
        self.check = ""

    def handle_starttag(self, tag, attrs):
        self.in_script |= tag in ("script", "style")
        self.in_cell |= tag == "td"
        self.in_check |= tag == "pre" and ("id", "granpipe-check") in attrs

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self.in_script = False
        elif tag == "td":
            self.in_cell = False
        elif tag == "pre":
            self.in_check = False

    def handle_data(self, data):
        if self.in_check:
            self.check += data
        elif self.in_cell and not self.in_script and data.strip():
            self.cells.append(data.strip())


def rendered_dom(report: Path, chromium: str) -> str:
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "report.html"
        html = report.read_text()
        end = html.rindex("</body>")
        page.write_text(html[:end] + USER + html[end:])
        proc = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={folder}/profile", "--dump-dom",
                               page.as_uri()], capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        sys.exit(f"check_report: {chromium} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path)
    parser.add_argument("--chromium", default="chromium")
    args = parser.parse_args()
    page = Page()
    page.feed(rendered_dom(args.report, args.chromium))
    shown = json.loads(page.check or "{}")
    expected = [f"results/figures/{figure}.png" for figure in FIGURES]
    missing = [path for path in expected if path not in page.cells]
    blank = [path for path in expected if path in page.cells and not shown.get(path)]
    if missing or blank:
        sys.exit(f"check_report: {args.report}: not listed: {missing or 'none'}; "
                 f"listed but no image shown: {blank or 'none'} (listed: {page.cells})")
    sizes = ", ".join(f"{Path(p).stem} {shown[p]} px" for p in expected)
    print(f"check_report: {args.report} lists and shows all {len(expected)} figures ({sizes})")


if __name__ == "__main__":
    main()
