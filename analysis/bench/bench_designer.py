"""The designer's latency: from a keystroke in the browser to the new coverage on the page.

For each instance, the designer is started with n cameras from the greedy, one camera is
selected, and its angle slider is moved one step with the arrow keys (yaw, 0.5 deg, for
physical instances; one 5 deg step of the turn for thesis ones) ``--repeats`` times. In the
page, a capture listener stamps the key and a MutationObserver the moment the panel shows
the next update number: their difference is what a user waits (the input to the server over
the websocket, evaluation, colours and frusta sent back, React drawing the panel). The server-side part
(evaluation, and evaluation with colours) is read from the designer's own timer.

    python analysis/bench/bench_designer.py [--instances dozer bulldozer-128] [--repeats 20]
        [--screenshot results/designer.png]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import cpo
from cpo import designer

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))  # the test suite's browser helper
from browser import chromium, close_notices

# armed before the key is pressed: a capture listener stamps the key, an observer the panel
ARM = """
window.__lat = null; window.__t0 = null;
const want = 'update ' + arguments[0] + ':';
document.addEventListener('keydown', e => { if (e.key.startsWith('Arrow')) window.__t0 = performance.now(); },
                          {capture: true, once: true});
const obs = new MutationObserver(() => {
  if (window.__t0 !== null && document.body.innerText.includes(want)) {
    obs.disconnect(); window.__t1 = performance.now(); window.__lat = window.__t1 - window.__t0; }
});
obs.observe(document.body, {subtree: true, childList: true, characterData: true});
"""


def _port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def _screenshot(app, drv, wait, target: Path) -> None:
    """The page as a user sees it after an optimization: the bound and gap pinned, camera 1
    selected with its view range; the browser's software-WebGL notice closed (viser shows it
    on machines without a GPU and has no option to leave it out)."""
    from selenium.webdriver.common.by import By

    app.method.value, app.limit.value = "highs", 60.0
    app.start_optimize(keep_locked=False)
    while app._busy:
        time.sleep(0.2)
    app.select(0)
    drv.get(app.url)  # a fresh page: no slider keeps the focus (and its tooltip) of the keystrokes
    wait.until(lambda d: "bound " in d.find_element(By.TAG_NAME, "body").text)
    time.sleep(3.0)
    close_notices(drv, settle_s=1.0)
    target.parent.mkdir(parents=True, exist_ok=True)
    drv.save_screenshot(str(target))


def measure(name: str, n: int, repeats: int, screenshot: Path | None, tmp: Path) -> dict:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait

    inst = cpo.instance(name)
    start = cpo.solve(inst, cpo.MaxCoverage(n=n), "greedy", progress=False)
    t = time.perf_counter()
    app = designer.run(inst, start, port=_port(), open_browser=False, out_dir=tmp)
    app.select(0)
    up_s = time.perf_counter() - t
    physical = app.design.physical
    label = "yaw (deg)" if physical else "turn (deg)"
    drv = chromium(tmp / f"profile-{name}")
    lat, server, evals, to_server, to_page = [], [], [], [], []
    try:
        t = time.perf_counter()
        drv.get(app.url)
        wait = WebDriverWait(drv, 120, poll_frequency=0.05)
        wait.until(lambda d: "coverage" in d.find_element(By.TAG_NAME, "body").text)
        page_s = time.perf_counter() - t
        time.sleep(2.0)  # let the scene finish arriving
        # the update times are in the closed Details folder: open it
        drv.find_element(By.XPATH, "//*[text()='Details']").click()
        wait.until(lambda d: "update " in d.find_element(By.TAG_NAME, "body").text)
        thumb = drv.find_element(
            By.XPATH, f"//*[text()='{label}']/ancestor::div[.//*[@role='slider']][1]//*[@role='slider']"
        )
        drv.set_script_timeout(30)
        for i in range(repeats):
            # one arrow key on the slider: one step of the angle (0.5 deg, or one 5 deg step of the grid's turn)
            now, lo, hi = (float(thumb.get_attribute(f"aria-value{k}")) for k in ("now", "min", "max"))
            right = (i // 3) % 2 == 0
            key = Keys.ARROW_RIGHT if (right and now < hi) or now <= lo else Keys.ARROW_LEFT
            want = app.revision + 1
            drv.execute_script(ARM, want)
            thumb.send_keys(key)
            ms = WebDriverWait(drv, 30, poll_frequency=0.02).until(lambda d: d.execute_script("return window.__lat;"))
            lat.append(float(ms))
            # the page's clock and the server's are the same machine's: split the round trip
            t0, t1 = drv.execute_script(
                "return [performance.timeOrigin + window.__t0, performance.timeOrigin + window.__t1];"
            )
            got, sent = app.timeline[want]
            to_server.append(1000 * got - t0)
            to_page.append(t1 - 1000 * sent)
            text = drv.find_element(By.TAG_NAME, "body").text
            line = next(x for x in text.splitlines() if x.startswith(f"update {want}:"))
            parts = line.split()
            evals.append(float(parts[2]))
            server.append(float(parts[5]))
            shown = float(next(x for x in text.splitlines() if x.startswith("coverage ")).split()[1])
            assert abs(shown - round(app.design.stats()["coverage_pct"], 2)) < 1e-9, (shown, app.design.stats())
        if screenshot is not None:
            _screenshot(app, drv, wait, screenshot.with_name(f"{screenshot.stem}-{name}{screenshot.suffix}"))
    finally:
        drv.quit()
        app.server.stop()
    return {
        "instance": name,
        "profile": inst.meta.get("profile"),
        "points": inst.n_points,
        "mounts": len(app.design.usable),
        "cameras": n,
        "start_s": up_s,
        "page_s": page_s,
        "eval_ms": statistics.median(evals),
        "server_ms": statistics.median(server),
        "to_server_ms": statistics.median(to_server),
        "to_page_ms": statistics.median(to_page),
        "roundtrip_median_ms": statistics.median(lat),
        "roundtrip_p90_ms": float(np.percentile(lat, 90)),
        "roundtrip_max_ms": max(lat),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", nargs="+", default=["dozer", "bulldozer-128"])
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--screenshot", type=Path, default=None)
    a = ap.parse_args(argv)
    import os
    import platform

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    print(
        "| instance | profile | points | mounts | cameras | designer start s | page load s | evaluation ms "
        "| server update ms | key to server ms | server to page ms | round trip median ms | p90 ms | max ms |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.instances:
            r = measure(name, a.n, a.repeats, a.screenshot, Path(tmp))
            print(
                f"| {r['instance']} | {r['profile']} | {r['points']} | {r['mounts']} | {r['cameras']} "
                f"| {r['start_s']:.1f} | {r['page_s']:.1f} | {r['eval_ms']:.1f} | {r['server_ms']:.1f} "
                f"| {r['to_server_ms']:.0f} | {r['to_page_ms']:.0f} | {r['roundtrip_median_ms']:.0f} "
                f"| {r['roundtrip_p90_ms']:.0f} | {r['roundtrip_max_ms']:.0f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
