"""The web page at / in a real headless browser (Debian's chromium through
chromedriver, driven by selenium) against a real uvicorn server; and its
data endpoints over HTTP."""

import io
import os
import shutil
import time

import httpx
import numpy as np
import pytest
from _server import serving

from lutserve import Policy, create_app
from lutserve.sim._simulate import Push, make_controller, simulate

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
browser = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                             reason="no chromium/chromedriver (the README's set-up installs them)")


@pytest.fixture(scope="module")
def driver():
    os.environ.setdefault("SE_AVOID_STATS", "true")  # selenium: no telemetry
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1300,1400", "--no-first-run", "--disable-extensions"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    d.set_page_load_timeout(60)
    yield d
    d.quit()


def _wait(driver, cond, timeout=30):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout).until(lambda d: cond(d))


def _load(driver, url):
    driver.get(url)
    _wait(driver, lambda d: d.find_element("id", "map").get_attribute("data-ready") == "1")
    assert driver.find_element("id", "error").text == ""


def _no_console_errors(driver):
    logs = driver.get_log("browser")
    assert not [e for e in logs if e["level"] == "SEVERE"], logs


def _all_local(driver, url):
    names = driver.execute_script(
        "return performance.getEntriesByType('resource').map(e => e.name)"
        ".concat([location.href])")
    assert names and all(n.startswith(url) for n in names), names


def _click(driver, fx, fy):
    """Click the map at fractions (fx, fy) of its plot box (y up)."""
    from selenium.webdriver.common.action_chains import ActionChains

    el = driver.find_element("id", "map")
    w, h = el.size["width"], el.size["height"]
    left, right, top, bottom = 62, 12, 12, 44  # the page's margins (app.js)
    px = left + fx * (w - left - right)
    py = top + (1 - fy) * (h - top - bottom)
    before = driver.find_element("id", "plan").get_attribute("data-seq")
    ActionChains(driver).move_to_element_with_offset(el, px - w / 2, py - h / 2).click() \
        .perform()
    _wait(driver, lambda d: d.find_element("id", "plan").get_attribute("data-seq") not in
          (None, "", before))
    plan = driver.find_element("id", "plan")
    return {k: plan.get_attribute(f"data-{k}") for k in
            ("x", "xdot", "y", "ydot", "t_s0", "t_s1", "p", "p_x", "p_y", "source", "reason",
             "ms")}


@browser
def test_page_loads_offline_and_answers_clicks_as_the_policy(paper_small_table, driver):
    policy = Policy.open(paper_small_table)
    with serving(create_app(policy=policy)) as url:
        _load(driver, url + "/")
        options = [o.get_attribute("value") for o in
                   driver.find_elements("css selector", "#field option")]
        assert options == ["T_s0", "T_s1", "p", "cost", "source"]
        for id_ in ("plane", "stance", "accel_y"):  # the 3-D controls
            assert not driver.find_element("id", id_).is_displayed(), id_
        info = driver.find_element("id", "table-info").text
        assert policy.table.attrs["table_hash"] in info and "provenance" in info
        assert driver.find_element("id", "title").text.endswith("live: sequential, time shift: off")
        # a 2-D table's commands: no v_y (its LIP has none); mu is dimensionless
        labels = [e.text.strip() for e in driver.find_elements("css selector", "#commands label")]
        assert labels == ["v_d [m/s]", "mu"], labels
        seen = set()
        for fx, fy in [(0.3, 0.6), (0.7, 0.2), (0.5, 0.5), (0.1, 0.9), (0.55, 0.45)]:
            d = _click(driver, fx, fy)
            q = policy.query(float(d["x"]), float(d["xdot"]))
            assert (float(d["t_s0"]), float(d["t_s1"]), float(d["p"])) == \
                (q.T_s0, q.T_s1, q.p)  # to the last bit
            assert (d["source"], d["reason"] or "") == (q.source, q.reason)
            seen.add(d["source"])
        # the page's t_elapsed and v_d go into the query
        driver.find_element("id", "t_elapsed").send_keys("0.25")
        driver.find_element("id", "v_d").send_keys("0.9")
        d = _click(driver, 0.6, 0.7)
        q = policy.query(float(d["x"]), float(d["xdot"]), t_elapsed=0.25, v_d=0.9)
        assert (float(d["t_s0"]), d["source"]) == (q.T_s0, q.source)
        _all_local(driver, url)
        _no_console_errors(driver)


def _png_colours(png: bytes) -> int:
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    return len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0))


@browser
def test_map_is_drawn_and_the_source_map_too(paper_small_table, driver):
    from selenium.webdriver.support.ui import Select

    with serving(create_app(paper_small_table)) as url:
        _load(driver, url + "/")
        m = driver.find_element("id", "map")
        assert _png_colours(m.screenshot_as_png) > 50  # a colour map, not a blank canvas
        bar = driver.find_element("id", "colorbar")
        assert _png_colours(bar.screenshot_as_png) > 20
        Select(driver.find_element("id", "field")).select_by_value("source")
        time.sleep(0.5)
        shot = m.screenshot_as_png
        import matplotlib.image as mpimg

        img = (mpimg.imread(io.BytesIO(shot), format="png")[..., :3] * 255).astype(int)
        red = np.all(np.abs(img - [214, 39, 40]) < 8, axis=-1).sum()
        assert red > 50  # the critical-line cells, where the policy goes live
        _no_console_errors(driver)


@browser
def test_simulate_button_runs_the_recovery(paper_small_table, driver):
    policy = Policy.open(paper_small_table)
    with serving(create_app(policy=policy)) as url:
        _load(driver, url + "/")
        for id_, value in (("accel", "12"), ("t_end", "4")):
            el = driver.find_element("id", id_)
            el.clear()
            el.send_keys(value)
        driver.find_element("id", "simulate").click()
        traj = driver.find_element("id", "trajectory")
        _wait(driver, lambda d: traj.get_attribute("data-steps") not in (None, ""))
        ref = simulate(policy.params, make_controller("policy", policy.params, policy),
                       push=Push(1.0, 0.1, 12.0), t_end=4.0)
        assert int(traj.get_attribute("data-steps")) == len(ref.steps)
        assert traj.get_attribute("data-fell") == str(ref.fell).lower()
        assert _png_colours(traj.screenshot_as_png) > 5
        assert "steps" in driver.find_element("id", "sim-summary").text
        _no_console_errors(driver)


@browser
def test_the_page_says_when_simulations_are_off(paper_small_table, driver):
    from lutserve.server import SimulateLimits

    with serving(create_app(paper_small_table, simulate=SimulateLimits(workers=0))) as url:
        _load(driver, url + "/")
        button = driver.find_element("id", "simulate")
        _wait(driver, lambda d: not button.is_enabled())
        assert "switched off" in driver.find_element("id", "sim-summary").text
        _no_console_errors(driver)


@browser
def test_3d_page_slices_and_queries(table_3d, driver):
    from selenium.webdriver.support.ui import Select

    policy = Policy.open(table_3d)
    with serving(create_app(policy=policy)) as url:
        _load(driver, url + "/")
        sliders = [e.get_attribute("id") for e in
                   driver.find_elements("css selector", "#sliders input")]
        assert sliders == ["idx-y", "idx-ydot"]
        assert driver.find_element("id", "title").text.endswith("time shift: on")
        for id_ in ("plane", "stance", "accel_y"):
            assert driver.find_element("id", id_).is_displayed(), id_
        Select(driver.find_element("id", "stance")).select_by_value("left")
        d = _click(driver, 0.4, 0.6)
        q = policy.query(float(d["x"]), float(d["xdot"]), y=float(d["y"]),
                         ydot=float(d["ydot"]), stance="left")
        assert (float(d["t_s0"]), float(d["p_x"]), float(d["p_y"])) == (q.T_s0, q.p_x, q.p_y)
        Select(driver.find_element("id", "plane")).select_by_value("lateral")
        _wait(driver, lambda dr: [e.get_attribute("id") for e in dr.find_elements(
            "css selector", "#sliders input")] == ["idx-x", "idx-xdot"])
        time.sleep(0.5)
        d = _click(driver, 0.5, 0.5)
        q = policy.query(float(d["x"]), float(d["xdot"]), y=float(d["y"]),
                         ydot=float(d["ydot"]), stance="left")
        assert float(d["p_y"]) == q.p_y
        el = driver.find_element("id", "accel_y")
        el.clear()
        el.send_keys("-1")
        driver.find_element("id", "simulate").click()
        traj = driver.find_element("id", "trajectory")
        _wait(driver, lambda dr: traj.get_attribute("data-steps") not in (None, ""))
        from lutserve.sim._simulate3d import Push3D, make_controller_3d, simulate_3d

        ref = simulate_3d(policy.params, make_controller_3d("policy", policy.params, policy),
                          push=Push3D(1.0, 0.1, 8.0, -1.0), t_end=5.0)
        assert int(traj.get_attribute("data-steps")) == len(ref.steps) > 0
        assert traj.get_attribute("data-fell") == str(ref.fell).lower()
        _all_local(driver, url)
        _no_console_errors(driver)


@browser
def test_api_docs_work_offline(paper_small_table, driver):
    with serving(create_app(paper_small_table)) as url:
        driver.get(url + "/docs")
        _wait(driver, lambda d: d.find_elements("css selector", ".swagger-ui .info"))
        assert "lutserve" in driver.find_element("css selector", ".swagger-ui .info").text
        _all_local(driver, url)
        driver.get(url + "/redoc")
        _wait(driver, lambda d: d.find_elements("css selector", ".api-content"))
        _all_local(driver, url)


# --- the data endpoints, over HTTP ---------------------------------------------

def test_field_slices_are_the_table(paper_small_table, table_3d):
    policy = Policy.open(paper_small_table)
    with serving(create_app(policy=policy)) as url:
        for k, name in enumerate(("T_s0", "T_s1", "p")):
            r = httpx.get(f"{url}/v1/table/field/{name}")
            assert r.status_code == 200 and r.headers["x-dtype"] == "float32"
            shape = tuple(map(int, r.headers["x-shape"].split(",")))
            arr = np.frombuffer(r.content, "<f4").reshape(shape)
            assert np.array_equal(arr, policy.table.values[..., k].astype(np.float32))
            again = httpx.get(f"{url}/v1/table/field/{name}",
                              headers={"If-None-Match": r.headers["etag"]})
            assert again.status_code == 304 and again.content == b""
        r = httpx.get(f"{url}/v1/table/field/source")
        cells = np.frombuffer(r.content, np.uint8).reshape(
            tuple(map(int, r.headers["x-shape"].split(","))))
        f = policy.table.flag
        assert np.array_equal(cells == 2, (f & 1) > 0)
        assert np.array_equal(cells == 0, f == 0)
        r = httpx.get(f"{url}/v1/table/field/cost")
        assert r.status_code == 200 and r.headers["x-shape"] == "41,81"
        for bad in ("/v1/table/field/q", "/v1/table/field/T_s0?plane=lateral",
                    "/v1/table/field/T_s0?plane=top", "/v1/table/field/T_s0?y=1"):
            r = httpx.get(url + bad)
            assert r.status_code == 422, bad
    p3 = Policy.open(table_3d)
    with serving(create_app(policy=p3)) as url:
        r = httpx.get(f"{url}/v1/table/field/p_y?y=2&ydot=3")
        arr = np.frombuffer(r.content, "<f4").reshape(9, 13)
        assert np.array_equal(arr, p3.table.values[:, :, 2, 3, 3].astype(np.float32))
        assert r.headers["x-fixed"] == "y=2,ydot=3"
        r = httpx.get(f"{url}/v1/table/field/T_s0?plane=lateral&x=4")
        assert r.headers["x-axes"] == "y,ydot" and r.headers["x-shape"] == "7,9"
        for bad in ("?y=7", "?y=-1", "?ydot=x", "?plane=lateral&x=9"):
            assert httpx.get(f"{url}/v1/table/field/T_s0{bad}").status_code == 422, bad


@pytest.mark.parametrize("body", [
    {"accel": 51}, {"accel": float("nan")}, {"t_end": 10.5}, {"t_end": 0}, {"duration": 0},
    {"duration": 3}, {"onset": -1}, {"onset": 6, "t_end": 5}, {"controller": "mpc"},
    {"bogus": 1}, {"accel_y": 2.0}, {"accel": "fast"}, [1, 2], "text"])
def test_bad_simulations_are_4xx(paper_small_table, body):
    import json

    with serving(create_app(paper_small_table)) as url:
        content = json.dumps(body).replace("NaN", "NaN") if not isinstance(body, str) else body
        r = httpx.post(f"{url}/v1/simulate", content=content,
                       headers={"content-type": "application/json"})
        assert r.status_code == 422, (body, r.text)
        assert httpx.get(f"{url}/healthz").status_code == 200


def test_simulation_answers_and_is_bounded(paper_small_table):
    policy = Policy.open(paper_small_table)
    app = create_app(policy=policy)
    with serving(app) as url:
        r = httpx.post(f"{url}/v1/simulate", json={"t_end": 10, "accel": -9}, timeout=60)
        assert r.status_code == 200
        sim = r.json()
        assert len(sim["t"]) == 1001 and sim["t"][-1] == pytest.approx(10.0)
        ref = simulate(policy.params, make_controller("policy", policy.params, policy),
                       push=Push(1.0, 0.1, -9.0), t_end=10.0)
        assert sim["n_steps"] == len(ref.steps) and sim["fell"] == ref.fell


@browser
def test_a_steered_table_takes_v_y_from_the_page(steer_table, driver):
    """The page of a 3-D table with v_d and v_y axes: a slider per axis off
    the map, an input per command (mu's too), and a click with v_y and mu
    set and a left stance is the policy's answer for them, to the bit."""
    from selenium.webdriver.support.ui import Select

    policy = Policy.open(steer_table)
    with serving(create_app(policy=policy)) as url:
        _load(driver, url + "/")
        sliders = [e.get_attribute("id") for e in
                   driver.find_elements("css selector", "#sliders input")]
        assert sliders == ["idx-y", "idx-ydot", "idx-v_d", "idx-v_y"]
        inputs = [e.get_attribute("id") for e in
                  driver.find_elements("css selector", "#commands input")]
        assert inputs == ["v_d", "v_y", "mu"]
        labels = [e.text.strip() for e in driver.find_elements("css selector", "#commands label")]
        assert labels == ["v_d [m/s]", "v_y [m/s]", "mu"], labels
        Select(driver.find_element("id", "stance")).select_by_value("left")
        driver.find_element("id", "v_y").send_keys("-0.13")
        driver.find_element("id", "v_d").send_keys("0.4")
        driver.find_element("id", "mu").send_keys("0.3")  # the friction cone
        for fx, fy in [(0.4, 0.6), (0.7, 0.3)]:
            d = _click(driver, fx, fy)
            q = policy.query(float(d["x"]), float(d["xdot"]), y=float(d["y"]),
                             ydot=float(d["ydot"]), stance="left",
                             commands={"v_d": 0.4, "v_y": -0.13, "mu": 0.3})
            assert (float(d["t_s0"]), float(d["p_x"]), float(d["p_y"]), d["source"]) == \
                (q.T_s0, q.p_x, q.p_y, q.source)
        _no_console_errors(driver)
