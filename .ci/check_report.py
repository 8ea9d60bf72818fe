"""Check a Snakemake report in a real headless browser: it loads and shows every figure and animation.

    python .ci/check_report.py results/report.html [--configfile config/smoke.yaml] [--chromium chromium]

The report is one HTML file whose JavaScript (React) builds the page from
data embedded in it; the figures are not in the page until a user opens
"Results". So the check loads a copy of the report with a short script added
that does what a user does: click "Results", then each result's view button,
and wait until the browser has decoded the image shown. Chromium runs it
headless (--dump-dom) and prints the page as it then is; this script reads the
results table and the images' decoded sizes from that DOM. An animation is
a page (HTML, shown in an iframe) that embeds a GIF: the script decodes that
GIF in the browser. It fails, naming them, if a figure of the workflow
(granpipe.workflow.FIGURES) or an animation of the config
(granpipe.workflow.animations, for the config files given, each merged over
config/config.yaml as Snakemake merges them) is missing from the table or its
image does not decode.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import yaml
from snakemake.utils import update_config

from granpipe.workflow import FIGURES, Plan
from granpipe.workflow.animations import FOLDER, clip_names

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  # timers run in virtual time, so the clicks below take no wall time
                  "--virtual-time-budget=60000"]

# Added before </body>. Writes {result path: width of its decoded image (0: none)} into #granpipe-check.
USER = """<script>
window.addEventListener("load", function () {
  const wait = (ms) => new Promise((done) => setTimeout(done, ms));
  const report = {};
  // an animation's page (HTML, shown in an iframe) embeds its GIF: decode that
  async function pageImageWidth(src) {
    const page = new DOMParser().parseFromString(await (await fetch(src)).text(), "text/html");
    const inner = page.querySelector("img");
    if (!inner) return 0;
    const img = new Image();
    img.src = inner.getAttribute("src");
    try { await img.decode(); } catch (err) { return 0; }
    return img.naturalWidth;
  }
  const link = (text) => [...document.querySelectorAll("#app a")].find((a) => a.textContent.trim() === text);
  async function open(text) {
    const a = link(text);
    if (a) { a.click(); await wait(700); }
    return Boolean(a);
  }
  async function home() {  // the breadcrumbs' first entry leads back to the menu
    const a = document.querySelector("#app nav ol li a");
    if (a) { a.click(); await wait(500); }
  }
  async function scanTable() {
    for (const row of document.querySelectorAll("#app table tbody tr")) {
      const path = row.querySelector("td").textContent.trim();
      const view = row.querySelector("a[iconname='eye']");
      report[path] = 0;
      if (!view) continue;
      view.click();
      await wait(500);
      const name = path.split("/").pop();  // the data URI of a result names its file
      if (name.endsWith(".html")) {
        const frame = document.querySelector(`#app iframe[src*="filename=${name};"]`);
        report[path] = frame ? await pageImageWidth(frame.getAttribute("src")) : 0;
        continue;
      }
      const img = document.querySelector(`#app img[src*="filename=${name};"]`);
      for (let tries = 0; img && tries < 20 && !(img.complete && img.naturalWidth); tries++) await wait(250);
      report[path] = img && img.complete ? img.naturalWidth : 0;
    }
  }
  // as a user would: each category of the menu ("Results" where there is one), each subcategory
  async function visit() {
    await wait(1000);
    const names = Object.keys(categories);
    for (const category of names) {
      const subcategories = Object.keys(categories[category]);
      for (const subcategory of subcategories) {
        await home();
        if (!await open(names.length === 1 ? "Results" : category)) continue;
        if (subcategories.length > 1 && !await open(subcategory)) continue;
        await scanTable();
      }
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
    """The check's JSON, {result path: decoded image width}, from the dumped DOM."""

    def __init__(self):
        super().__init__()
        self.in_check = False
        self.check = ""

    def handle_starttag(self, tag, attrs):
        self.in_check |= tag == "pre" and ("id", "granpipe-check") in attrs

    def handle_endtag(self, tag):
        if tag == "pre":
            self.in_check = False

    def handle_data(self, data):
        if self.in_check:
            self.check += data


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


def expected_results(configfiles: list[Path]) -> list[str]:
    """Every figure's PNG and every animation's page that the config's workflow makes."""
    config = yaml.safe_load(Path("config/config.yaml").read_text())
    for path in configfiles:
        update_config(config, yaml.safe_load(path.read_text()))
    clips = clip_names(Plan.from_config(config), config["animations"])
    return ([f"results/figures/{figure}.png" for figure in FIGURES]
            + [f"{FOLDER}/{clip}.html" for clip in clips])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path)
    parser.add_argument("--configfile", type=Path, nargs="*", default=[],
                        help="the config files the workflow ran with (over config/config.yaml)")
    parser.add_argument("--chromium", default="chromium")
    args = parser.parse_args()
    expected = expected_results(args.configfile)
    page = Page()
    page.feed(rendered_dom(args.report, args.chromium))
    shown = json.loads(page.check or "{}")
    missing = [path for path in expected if path not in shown]
    blank = [path for path in expected if path in shown and not shown[path]]
    if missing or blank:
        sys.exit(f"check_report: {args.report}: not listed: {missing or 'none'}; "
                 f"listed but no image shown: {blank or 'none'} (listed: {sorted(shown)})")
    sizes = ", ".join(f"{Path(p).stem} {shown[p]} px" for p in expected)
    print(f"check_report: {args.report} lists and shows all {len(expected)} figures and animations ({sizes})")


if __name__ == "__main__":
    main()
