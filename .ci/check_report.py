"""Check a Snakemake report in a real headless browser: it loads and shows every figure and animation.

    python .ci/check_report.py results/report.html [--configfile config/smoke.yaml] [--chromium chromium]
        [--screenshot docs/report.png [--show CATEGORY SUBCATEGORY PATH]]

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

# Browser-side helpers of both scripts below: a user's clicks through the report's menu.
NAVIGATION = """
  const wait = (ms) => new Promise((done) => setTimeout(done, ms));
  const link = (text) => [...document.querySelectorAll("#app a")].find((a) => a.textContent.trim() === text);
  // poll: on a loaded machine the menu may render after the first wait (1 in 4 runs missed it)
  async function until(find, tries = 40) {
    for (let i = 0; i < tries; i++) { const found = find(); if (found) return found; await wait(250); }
    return null;
  }
  async function open(text) {
    const a = await until(() => link(text));
    if (a) { a.click(); await wait(700); }
    return Boolean(a);
  }
  async function home() {  // the breadcrumbs' first entry leads back to the menu
    const a = document.querySelector("#app nav ol li a");
    if (a) { a.click(); await wait(500); }
  }
"""

# Added before </body>. Writes {result path: width of its decoded image (0: none)} into
# #granpipe-check, for every result listed in a results table.
USER = """<script>
window.addEventListener("load", function () {""" + NAVIGATION + """  const report = {};
  // an animation's page (HTML, shown in an iframe) embeds its GIF: decode that
  async function pageImageWidth(src) {
    const page = new DOMParser().parseFromString(await (await fetch(src)).text(), "text/html");
    const inner = page.querySelector("img");
    if (!inner) return 0;
    const img = new Image();
    img.src = inner.getAttribute("src");
    // bounded: a decode or fetch that never settles must not hold the whole check back
    try { await Promise.race([img.decode(), wait(5000).then(() => { throw "timeout"; })]); }
    catch (err) { return 0; }
    return img.naturalWidth;
  }
  async function scanTable() {
    await until(() => document.querySelector("#app table tbody tr"));
    for (const row of document.querySelectorAll("#app table tbody tr")) {
      const path = row.querySelector("td").textContent.trim();
      const view = row.querySelector("a[iconname='eye']");
      report[path] = 0;
      if (!view) continue;
      view.click();
      await wait(500);
      const name = path.split("/").pop();  // the data URI of a result names its file
      if (name.endsWith(".html")) {
        // polled, and the decode tried again: under load the frame can come after the
        // first look, and a decode lose its race against the (virtual-time) timeout
        // (CI on d1de28c: fig2_positions_G20 read 0; the same report passed 3 of 3 after)
        const frame = await until(() => document.querySelector(`#app iframe[src*="filename=${name};"]`), 20);
        let width = 0;
        for (let tries = 0; frame && !width && tries < 3; tries++)
          width = await Promise.race([pageImageWidth(frame.getAttribute("src")), wait(8000).then(() => 0)]);
        report[path] = width;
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
  // the result so far is in the page after every step, so a dump taken early names what was left
  const out = document.createElement("pre");
  out.id = "granpipe-check";
  document.body.appendChild(out);
  const timer = setInterval(() => { out.textContent = JSON.stringify(report); }, 100);
  visit().finally(() => { clearInterval(timer); out.textContent = JSON.stringify(report); });
});
</script>"""

# Added before </body> for --screenshot: opens one result (category, subcategory, path), as a user would.
SHOW = """<script>
window.addEventListener("load", function () {""" + NAVIGATION + """
  async function show([category, subcategory, path]) {
    await wait(1000);
    const single = Object.keys(categories).length === 1;
    if (!await open(single ? "Results" : category)) return;
    if (Object.keys(categories[category]).length > 1 && !await open(subcategory)) return;
    const row = [...document.querySelectorAll("#app table tbody tr")].find(
      (r) => r.querySelector("td").textContent.trim() === path);
    const view = row && row.querySelector("a[iconname='eye']");
    if (view) view.click();
  }
  show(SHOWN);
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


def run_chromium(report: Path, script: str, chromium: str, *flags: str) -> str:
    """Load a copy of the report with ``script`` added before </body>; Chromium's stdout."""
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "report.html"
        html = report.read_text()
        end = html.rindex("</body>")
        page.write_text(html[:end] + script + html[end:])
        proc = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={folder}/profile", *flags,
                               page.as_uri()], capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        sys.exit(f"check_report: {chromium} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc.stdout


def rendered_dom(report: Path, chromium: str) -> str:
    return run_chromium(report, USER, chromium, "--dump-dom")


def screenshot(report: Path, chromium: str, png: Path, shown: list[str], size: str) -> None:
    """A PNG of the report with one result opened (``shown``: category, subcategory, path)."""
    script = SHOW.replace("SHOWN", json.dumps(shown))
    run_chromium(report, script, chromium, f"--screenshot={png.resolve()}", f"--window-size={size}",
                 "--hide-scrollbars")
    print(f"check_report: wrote {png}")


def expected_results(configfiles: list[Path]) -> list[str]:
    """Every figure's PNG and every animation's page that the config's workflow makes."""
    config = yaml.safe_load(Path("config/config.yaml").read_text())
    for path in configfiles:
        update_config(config, yaml.safe_load(path.read_text()))
    clips = clip_names(Plan.from_config(config), config.get("animations"))
    return ([f"results/figures/{figure}.png" for figure in FIGURES]
            + [f"{FOLDER}/{clip}.html" for clip in clips])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path)
    parser.add_argument("--configfile", type=Path, nargs="*", default=[],
                        help="the config files the workflow ran with (over config/config.yaml)")
    parser.add_argument("--chromium", default="chromium")
    parser.add_argument("--screenshot", type=Path, help="also write a PNG of the report showing --show")
    parser.add_argument("--show", nargs=3, metavar=("CATEGORY", "SUBCATEGORY", "PATH"),
                        default=["Animations", "States of Fig. 2", "results/animations/fig2_positions_G20.html"])
    parser.add_argument("--window-size", default="1200,760", help="of the screenshot, WIDTH,HEIGHT pixels")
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
    if args.screenshot:
        screenshot(args.report, args.chromium, args.screenshot, args.show, args.window_size)


if __name__ == "__main__":
    main()
