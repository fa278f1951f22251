"""The designer: its design model without a browser, and the web app in a real headless
Chromium (Debian's, driven by Selenium with Debian's chromedriver)."""

import dataclasses
import shutil
import socket
import time
import types
from pathlib import Path

import numpy as np
import pytest
from browser import binaries, chromium, close_notices

import cpo
from cpo.designer import Design, DesignCamera, start_poses
from cpo.generators.rules import rule_of
from cpo.solvers.result import Status

CHROMIUM, DRIVER = binaries()


def test_design_model_edits_evaluates_and_saves(tmp_path):
    inst = cpo.instance("car-S")
    d = Design(inst)
    i = d.add(d.mounts[d.usable[0]] + 0.01)
    assert i == 0 and d.cameras[0].mount == d.usable[0]
    before = d.stats()
    d.turn(0, yaw=20.0, pitch=30.0)
    after = d.stats()
    assert d.cameras[0].yaw == 20.0 and after["eval_ms"] < 100
    r = d.to_result()
    ev = rule_of(inst).evaluate(r.cameras)
    assert r.verified and r.coverage_pct == pytest.approx(after["coverage_pct"])
    assert float(inst.weights[ev.views > 0].sum()) == r.covered_weight
    assert d.undo() and d.cameras[0].yaw != 20.0 and d.stats()["coverage_pct"] == pytest.approx(before["coverage_pct"])
    assert d.redo() and d.cameras[0].yaw == 20.0
    d.set_locked(0, True)
    d.add(d.mounts[d.usable[-1]])
    opt = d.optimize("local-search", n=4, keep_locked=True)
    assert (
        opt.verified and len(d.cameras) == 4 and d.cameras[0].locked and d.cameras[0].mount == r.cameras[0].position_id
    )
    # the locked camera stays exactly as turned (yaw 20 is between the grid's 15-degree steps):
    # the others are placed on what it misses, and the bound holds for the design as it is
    assert (d.cameras[0].yaw, d.cameras[0].pitch) == (20.0, 30.0)
    exact = d.optimize("highs", n=4, keep_locked=True)
    assert exact.status == Status.OPTIMAL and (d.cameras[0].yaw, d.cameras[0].pitch) == (20.0, 30.0)
    covered = d.stats()["coverage_pct"] * float(inst.weights.sum()) / 100
    assert d.last_bound == pytest.approx(covered)  # proven: nothing better keeps that camera
    assert len({c.mount for c in d.cameras}) == 4
    path = tmp_path / "d.json"
    d.to_result().to_json(path)
    e = Design(inst)
    e.load(cpo.load_result(path))
    assert e.cameras == d.cameras


def test_a_solver_result_opens_as_the_same_design():
    """A result's cameras (instance poses: world yaw and yaw from the mount's heading) open in
    the designer as the same cameras, with the same coverage."""
    inst = cpo.instance("car-S")
    g = cpo.solve(inst, cpo.MaxCoverage(n=3), "greedy", progress=False)
    d = Design(inst)
    d.load(g)
    assert all(d.valid(c) for c in d.cameras)
    assert d.stats()["coverage_pct"] == pytest.approx(g.coverage_pct)
    assert [d.nearest_pose(c) for c in d.cameras] == list(g.selected)
    cam = d.camera(d.cameras[0])
    assert cam.yaw_deg == pytest.approx(g.cameras[0].yaw_deg) and cam.yaw_offset_deg == g.cameras[0].yaw_offset_deg
    assert np.allclose(cam.view, g.cameras[0].view)
    assert start_poses(inst, g) == tuple(g.selected)
    off = types.SimpleNamespace(
        cameras=[
            dataclasses.replace(g.cameras[1], pose_id=None, position_id=None, source="mr level-1 cluster centre 3")
        ]
    )
    with pytest.raises(cpo.InputError, match="camera 0 \\(mr level-1 cluster centre 3\\)"):
        start_poses(inst, off)


def test_thesis_designs_use_grid_orientations():
    inst = cpo.instance("car-S", profile="thesis")
    d = Design(inst)
    m = int(d.usable[3])
    d.add(d.mounts[m])
    allowed = inst.column("poses", "orientation")[inst.position_of_pose == m]
    other = int(next(o for o in allowed if o != d.cameras[0].orientation))
    d.turn(0, orientation=other)
    r = d.to_result()
    assert r.verified and d.cameras[0].orientation == other and r.cameras[0].pose_id is not None
    assert d.stats()["coverage_pct"] == pytest.approx(r.coverage_pct) and r.coverage_pct > 0
    # an orientation the thesis's rule rejects at this mount is shown as such, never as coverage
    banned = next(o for o in range(d.orientations.count) if not d.valid(DesignCamera(m, orientation=o)))
    d.turn(0, orientation=banned)
    bad = d.to_result()
    assert not bad.verified and "vehicle voxels" in bad.verification and not d.valid(d.cameras[0])


def test_thesis_orientations_are_turned_in_degrees_in_the_panel():
    """The panel sets a thesis camera by a turn in degrees about the cross's yaw or pitch axis:
    each of the 97 grid orientations is one (axis, angle), and the angle is the rotation of
    the primary direction that the grid's own generator makes."""
    from cpo import designer
    from cpo.generators.orientations import Pub1CodeNine, ThesisCross, camera_frame, rodrigues

    for o in (ThesisCross(), ThesisCross(5.0, 3), Pub1CodeNine()):
        assert [o.index_of(*o.turn_of(k)) for k in range(o.count)] == list(range(o.count))
    o = ThesisCross()
    d0 = np.array([[0.3, -0.5, 0.8]])
    right, up = camera_frame(d0)
    for axis, step in ((0, 7), (1, -24), (0, -1)):
        turned = rodrigues(d0, (up, right)[axis], np.deg2rad(step * 5.0))
        assert np.allclose(o.pick(d0, np.array([o.index_of(axis, step)])), turned)
    with pytest.raises(cpo.InputError, match=r"-24\.\.24 steps"):
        o.index_of(0, 25)

    inst = cpo.instance("car-S", profile="thesis")
    app = designer.run(inst, port=0, open_browser=False)
    try:
        d = app.design
        app.select(d.add(d.mounts[int(d.usable[3])]))
        assert app.axis.options == o.turn_axes and app.orient.min == -120 and app.orient.max == 120
        axis, step = o.turn_of(d.cameras[0].orientation)
        assert app.orient.value == 5.0 * step
        app.axis.value = o.turn_axes[1]
        app.orient.value = -15.0  # set as the page would
        assert d.cameras[0].orientation == o.index_of(1, -3)
        assert "heading" in app.angles.content and "down" in app.angles.content
        app.orient.value = "nan"
        assert "ignored" in app.note.content and d.cameras[0].orientation == o.index_of(1, -3)
        app.select(None)
        assert app.orient.disabled and app.axis.disabled and (app.axis.value, app.orient.value) == (o.turn_axes[0], 0)
        app.select(0)
        assert (app.axis.value, app.orient.value) == (o.turn_axes[1], -15.0)
    finally:
        app.server.stop()


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="Debian's chromium and chromium-driver are not installed")
def test_the_designer_in_a_real_browser(tmp_path):
    """Add a camera by clicking the vehicle, turn it through the page, check the coverage
    shown against cpo's own evaluation, save the design and solve from it."""
    from selenium.common.exceptions import ElementClickInterceptedException
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait

    from cpo import designer

    inst = cpo.instance("car-S")
    app = designer.run(inst, port=_free_port(), open_browser=False, out_dir=tmp_path)
    drv = chromium(tmp_path / "chromium-profile")
    try:
        drv.get(app.url)
        wait = WebDriverWait(drv, 60, poll_frequency=0.05)
        wait.until(lambda d: "coverage" in d.find_element(By.TAG_NAME, "body").text)
        canvas = drv.find_element(By.TAG_NAME, "canvas")
        time.sleep(2)  # the scene arrives after the panel
        close_notices(drv)  # viser's software-WebGL notice (no GPU here) would cover the screenshots
        keep = Path(__file__).resolve().parents[2] / "results"  # the issue asks for them under results/
        keep.mkdir(exist_ok=True)
        key_texts = ("coverage", "grey: no view", "Delete camera", "the rest", "stop", "undo", "save", "picture")

        def in_view(stage: str, texts=key_texts) -> None:
            """Screenshot the page at ``stage`` and assert the key elements are inside the 1400 x
            900 viewport, unscrolled (bounding boxes from the DOM)."""
            close_notices(drv)  # one raised since
            drv.save_screenshot(str(keep / f"designer-e2e-{stage}.png"))
            seen, height, width = drv.execute_script(
                """const out = {};
                for (const e of document.querySelectorAll('p, button')) {
                  const t = e.innerText.trim(), r = e.getBoundingClientRect();
                  if (!t || r.height <= 0) continue;
                  for (const line of t.split('\\n')) out[line] = [r.top, r.bottom, r.left, r.right];
                }
                return [out, window.innerHeight, window.innerWidth];"""
            )
            assert width == 1400 and height >= 700, (width, height)  # the viewport of a 1400 x 900 window
            for text in texts:
                key = next((k for k in seen if k.startswith(text)), None)
                assert key is not None, (stage, text, sorted(seen))
                top, bottom, left, right = seen[key]
                assert top >= 0 and bottom <= height and left >= 0 and right <= width, (stage, text, seen[key])

        in_view("initial")
        ActionChains(drv).move_to_element(canvas).click().perform()  # the vehicle is at the view's centre
        wait.until(lambda d: len(app.design.cameras) == 1)
        wait.until(lambda d: "with 1 cameras" in d.find_element(By.TAG_NAME, "body").text)

        def shown() -> float:
            text = drv.find_element(By.TAG_NAME, "body").text
            line = next(x for x in text.splitlines() if x.startswith("coverage "))
            return float(line.split()[1])

        assert shown() > 0  # the first camera already sees part of the ground
        in_view("camera-added")
        box = drv.find_element(
            By.XPATH, "//*[text()='yaw (deg)']/ancestor::div[.//input[@type='text']][1]//input[@type='text']"
        )
        target = 25.0 if abs(app.design.cameras[0].yaw - 25.0) > 1 else -25.0
        box.send_keys(Keys.CONTROL, "a")
        box.send_keys(str(target), Keys.ENTER)
        wait.until(lambda d: abs(app.design.cameras[0].yaw - target) < 1e-6)
        wait.until(lambda d: abs(shown() - round(app.design.stats()["coverage_pct"], 2)) < 1e-9)
        page = shown()
        result = app.design.to_result()
        again = rule_of(inst).evaluate(result.cameras).views
        assert page == pytest.approx(100 * float(inst.weights[again > 0].sum()) / float(inst.weights.sum()), abs=0.005)
        assert app.design.cameras[0].yaw == target
        assert page == pytest.approx(app.design.stats()["coverage_pct"], abs=0.005)

        def press(label: str) -> None:
            button = drv.find_element(By.XPATH, f"//button[.//*[text()='{label}'] or text()='{label}']")

            def clicked(_d) -> bool:  # a panel animation may still cover the button for a moment
                try:
                    button.click()
                    return True
                except ElementClickInterceptedException:
                    return False

            wait.until(clicked)

        press("save")
        saved = tmp_path / "design.json"
        wait.until(lambda d: saved.is_file())
        shot = tmp_path / "designer.png"
        drv.save_screenshot(str(shot))
        from PIL import Image

        pixels = np.asarray(Image.open(shot).convert("RGB")).reshape(-1, 3)
        # the 3-D view was drawn: the vehicle's shading, the points' colours and the frustum
        assert len(np.unique(pixels, axis=0)) > 200
        assert (np.abs(pixels.astype(int) - [26, 158, 58]).sum(axis=1) < 60).sum() > 50  # green: seen once
        shutil.copyfile(shot, keep / "designer-e2e.png")
        # Optimize from the page ("the rest": local search places the other cameras): the outcome
        # beside its buttons, the bound and gap pinned in the summary, everything still in view
        app.locked.value = True  # the camera turned above stays; two more are placed
        app.n.value, app.limit.value = 3, 30.0
        press("the rest")
        wait.until(lambda d: "done in" in d.find_element(By.TAG_NAME, "body").text)
        wait.until(lambda d: "with 3 cameras" in d.find_element(By.TAG_NAME, "body").text)
        wait.until(lambda d: "bound " in d.find_element(By.TAG_NAME, "body").text)
        in_view("optimized", (*key_texts, "bound ", "done in", "design.json: "))
        assert (app.yaw.value, app.pitch.value) == (0.0, app.design.model.pitch_min)  # none selected: neutral
        done = next(x for x in drv.find_element(By.TAG_NAME, "body").text.splitlines() if x.startswith("done in"))
        assert f": {shown():.2f} %" in done  # the outcome is the design's own coverage
        lines = drv.find_element(By.TAG_NAME, "body").text.splitlines()
        assert any(x.startswith("design.json: ") and x.endswith(" %, an earlier design") for x in lines), lines
        assert len(app.design.cameras) == 3 and app.design.cameras[0].yaw == target  # its first camera kept
        page = shown()
    finally:
        drv.quit()
        app.server.stop()
    design = cpo.load_result(saved)
    assert design.verified and design.method == "design" and len(design.cameras) == 1
    assert app.design.stats()["coverage_pct"] == pytest.approx(page, abs=0.005) and page > design.coverage_pct
    from cpo.cli import main

    assert (
        main(
            [
                "solve",
                "car-S",
                "--n",
                "3",
                "--solver",
                "local-search",
                "--start",
                str(saved),
                "--json",
                str(tmp_path / "from-design.json"),
                "--no-scene",
                "--no-picture",
                "--quiet",
            ]
        )
        == 0
    )
    solved = cpo.load_result(tmp_path / "from-design.json")
    assert solved.verified and len(solved.cameras) == 3 and solved.coverage_pct >= design.coverage_pct
    assert Path(shot).is_file() and np.isfinite(page)


def test_a_bad_or_taken_port_is_an_error_not_a_hang(capsys):
    import re

    from cpo import designer
    from cpo.cli import main
    from cpo.core.errors import InputError

    inst = cpo.instance("car-S")
    for port in (-1, 70_000):
        with pytest.raises(InputError, match=re.escape("expected a port number 0..65535")):
            designer.run(inst, port=port, open_browser=False)
    assert main(["design", "car-S", "--port", "70000", "--no-browser"]) == 2
    assert "expected a port number" in capsys.readouterr().err
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=re.escape(f"--port {port}: 127.0.0.1:{port} is in use")):
            designer.run(inst, port=port, open_browser=False)


def test_the_designer_admits_only_its_own_page_with_the_token(tmp_path):
    """The page needs the run's token; the websocket needs the token's cookie and the
    designer's own origin: a local process or another origin's page is refused (403)."""
    import urllib.error
    import urllib.request

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    from cpo import designer

    app = designer.run(cpo.instance("dozer"), port=0, open_browser=False, out_dir=tmp_path)
    try:
        port = app.server.get_port()
        base = f"http://127.0.0.1:{port}/"
        with pytest.raises(urllib.error.HTTPError) as no_token:
            urllib.request.urlopen(base, timeout=20)
        assert no_token.value.code == 403
        with pytest.raises(urllib.error.HTTPError) as wrong:
            urllib.request.urlopen(base + "?token=guess", timeout=20)
        assert wrong.value.code == 403
        with urllib.request.urlopen(app.url, timeout=20) as page:
            assert page.status == 200 and b"<html" in page.read(2000).lower()
            cookie = page.headers["Set-Cookie"].split(";")[0]
        assert "HttpOnly" in page.headers["Set-Cookie"] and "SameSite=Strict" in page.headers["Set-Cookie"]
        ws, own = f"ws://127.0.0.1:{port}", base.rstrip("/")
        tries = [({}, own), ({"Cookie": cookie}, "http://evil.example"), ({"Cookie": cookie}, None)]
        tries.append(({"Cookie": "cpo_designer=guess"}, own))
        for headers, origin in tries:
            with pytest.raises(InvalidStatus) as refused:
                connect(ws, additional_headers=headers, origin=origin, open_timeout=20, subprotocols=["viser-v1"])
            assert refused.value.response.status_code == 403
        with connect(ws, additional_headers={"Cookie": cookie}, origin=own, open_timeout=20) as ok:
            assert ok.protocol is not None  # the designer's own page gets its websocket
    finally:
        app.server.stop()


def test_the_panels_files_stay_in_the_runs_folder_and_its_numbers_are_checked(tmp_path):
    from cpo import designer

    app = designer.run(cpo.instance("dozer"), port=0, open_browser=False, out_dir=tmp_path / "run")
    try:
        for bad in ("../escaped.json", "/etc/cpo.json", "sub/x.json", "..", ""):
            app.path.value = bad
            with pytest.raises(cpo.InputError, match="plain file name"):
                app.file(".json")
        app.path.value = "mine.txt"
        assert app.file(".json") == tmp_path / "run" / "mine.json"
        assert app.save_to(app.file(".json")).is_file()
        assert not (tmp_path / "escaped.json").exists()
        (tmp_path / "elsewhere.json").write_text("{}")
        (tmp_path / "run" / "link.json").symlink_to(tmp_path / "elsewhere.json")  # a link out of the folder
        app.path.value = "link"
        with pytest.raises(cpo.InputError, match="outside"):
            app.file(".json")
        assert (tmp_path / "elsewhere.json").read_text() == "{}"
        app.n.value = 100_000  # beyond the panel's limits, as a script could send it
        app.start_optimize(keep_locked=False)
        assert "not started" in app.progress_md.content and "cameras n" in app.progress_md.content
        assert not app._busy
    finally:
        app.server.stop()
