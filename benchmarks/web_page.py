"""The web page's first paint and click latency in headless Chromium, and its
screenshot for docs/http.md.

Run: python benchmarks/web_page.py [TABLE] [--loads 5] [--clicks 20]
     [--screenshot docs/figures/web_page.png]

Starts `lutserve serve TABLE` (default tables/paper.zarr) on a loopback
port, opens `/` in Debian's chromium (headless, through chromedriver) with
the browser cache off, and reports: the first paint of the map (the page's
``performance.now()`` when the map is drawn, from the start of the
navigation) over ``--loads`` cold loads; the time from a click on the map to
the plan on the page over ``--clicks`` clicks (the query's round trip, as
the page measures it). Each click's plan is checked against
``Policy.query`` on the same state, to the last bit. The longest walk
``POST /v1/simulate`` allows (10 s) is timed end to end with the policy and
the live holistic solver. Then a push recovery is simulated on the page
and the whole page saved as a PNG.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
from _machine import describe, free_port

from lutserve import Policy

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default=str(ROOT / "tables/paper.zarr"))
    ap.add_argument("--loads", type=int, default=5)
    ap.add_argument("--clicks", type=int, default=20)
    ap.add_argument("--screenshot", default=str(ROOT / "docs/figures/web_page.png"))
    args = ap.parse_args()
    chromium, driver_exe = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver_exe):
        sys.exit("needs Debian's chromium and chromium-driver (apt-get install chromium "
                 "chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.support.ui import WebDriverWait

    pol = Policy.open(args.table)
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve", args.table,
                               "--port", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              "--window-size=1300,1420", "--no-first-run"):
        opts.add_argument(a)
    try:
        deadline = time.time() + 60
        while True:
            try:
                with urllib.request.urlopen(f"{url}/readyz", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if time.time() > deadline or server.poll() is not None:
                sys.exit("the server did not become ready")
            time.sleep(0.2)
        d = webdriver.Chrome(service=Service(driver_exe), options=opts)
        try:
            d.execute_cdp_cmd("Network.setCacheDisabled", {"cacheDisabled": True})
            paints = []
            for _ in range(args.loads):
                d.get(url + "/")
                WebDriverWait(d, 30).until(
                    lambda dr: dr.find_element("id", "map").get_attribute("data-ready") == "1")
                paints.append(float(d.find_element("id", "map").get_attribute("data-paint-ms")))
            el = d.find_element("id", "map")
            w, h = el.size["width"], el.size["height"]
            rng = np.random.default_rng(0)
            clicks, same = [], 0
            for _ in range(args.clicks):
                fx, fy = rng.uniform(0.05, 0.95, 2)
                px, py = 62 + fx * (w - 74), 12 + (1 - fy) * (h - 56)
                before = d.find_element("id", "plan").get_attribute("data-seq")
                ActionChains(d).move_to_element_with_offset(el, px - w / 2, py - h / 2) \
                    .click().perform()
                WebDriverWait(d, 30).until(lambda dr, b=before: dr.find_element(
                    "id", "plan").get_attribute("data-seq") not in (None, "", b))
                plan = d.find_element("id", "plan")
                clicks.append(float(plan.get_attribute("data-ms")))
                q = pol.query(float(plan.get_attribute("data-x")),
                              float(plan.get_attribute("data-xdot")))
                same += float(plan.get_attribute("data-t_s0")) == q.T_s0 and \
                    float(plan.get_attribute("data-p")) == q.p
            # the longest walk /v1/simulate allows, over HTTP, per controller
            sims = {}
            for ctl in ("policy", "holistic"):
                body = json.dumps({"t_end": 10.0, "accel": 4.0, "controller": ctl}).encode()
                best = float("inf")
                for _ in range(3):
                    req = urllib.request.Request(f"{url}/v1/simulate", data=body, headers={
                        "Content-Type": "application/json"})
                    t0 = time.perf_counter()
                    with urllib.request.urlopen(req, timeout=60) as r:
                        answer = json.loads(r.read())
                    best = min(best, time.perf_counter() - t0)
                sims[ctl] = (best, answer["n_steps"], len(answer["t"]))
            d.find_element("id", "simulate").click()
            WebDriverWait(d, 60).until(lambda dr: dr.find_element(
                "id", "trajectory").get_attribute("data-steps") not in (None, ""))
            Path(args.screenshot).parent.mkdir(parents=True, exist_ok=True)
            d.save_screenshot(args.screenshot)
        finally:
            d.quit()
    finally:
        server.terminate()
        server.wait(timeout=20)
    print(describe())
    print(f"{args.table}, lutserve serve (1 worker) on loopback, headless {chromium}")
    print(f"first paint of the map, {args.loads} cold loads (cache off): median "
          f"{np.median(paints):.0f} ms, max {max(paints):.0f} ms (goal < 1000 ms)")
    print(f"click to plan, {args.clicks} clicks: median {np.median(clicks):.1f} ms, max "
          f"{max(clicks):.1f} ms (goal < 100 ms); {same}/{args.clicks} plans equal "
          "Policy.query to the bit")
    for ctl, (sec, steps, samples) in sims.items():
        print(f"POST /v1/simulate, a 10 s walk ({steps} steps, {samples} samples), {ctl}: "
              f"{sec * 1e3:.0f} ms end to end (best of 3)")
    print(f"screenshot: {args.screenshot}")


if __name__ == "__main__":
    main()
