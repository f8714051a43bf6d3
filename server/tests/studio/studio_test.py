"""Quill Studio in a real browser (Debian's Chromium, driven by Playwright): every input goes
through the browser's own input pipeline (mouse and keyboard events that Chromium
dispatches), never through calls into the page's scripts.

Run by server/tests/server/studio.rs, which passes the programs' directory, the workspace and an
output directory. It starts `quill-server serve` (a Zenoh router on a free loopback port)
and `quill-bridge run --sim`, and then:

- draws the 3 demos of data/u6c38_n3.json on the sheet, stroke by stroke, at their own
  timing, and checks what the server stored against what was drawn (<= 0.5 mm, <= 20 ms);
- learns them through the page, checks the skill against `quill learn` on the stored demos
  (`stats` aside) and the mean drawn on the page against the model's `gmr.mean` (<= 1 px);
- previews rollouts with the sliders (keyboard), sends the skill to the simulated Baxter and
  waits for `done` and the pen trace on the page;
- shows a clear message for a tap, a demo with the wrong stroke count and a server that
  stopped, and loses nothing already stored;
- with tokens, lets a read-only token look but not teach.

It writes its figures to OUT/studio.json and a screenshot to OUT/studio.png.
"""

import asyncio
import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

from playwright.async_api import async_playwright, expect

BIN, ROOT, OUT = sys.argv[1], sys.argv[2], sys.argv[3]
CHROMIUM = os.environ.get("QUILL_CHROMIUM", "/usr/bin/chromium")
BOX = 0.1  # the sheet's writing box, m
FIGURES = {}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def check(condition, message):
    if not condition:
        raise AssertionError(message)


class Program:
    """One of Quill's programs as a child process, its output in a log file."""

    def __init__(self, name, args, workdir, env=None):
        self.name = name
        self.log_path = os.path.join(workdir, f"{name}.log")
        log = open(self.log_path, "w")
        full_env = dict(os.environ, RUST_LOG="info,zenoh=warn")
        full_env.update(env or {})
        self.process = subprocess.Popen(
            [os.path.join(BIN, args[0])] + args[1:],
            cwd=workdir,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=full_env,
        )

    def log(self):
        with open(self.log_path) as f:
            return f.read()

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


class Site:
    """A server (a Zenoh router on a free port) and, when asked, a simulated Baxter."""

    def __init__(self, workdir, tokens=None):
        self.workdir = workdir
        os.makedirs(workdir, exist_ok=True)
        self.http_port = free_port()
        self.zenoh_port = free_port()
        self.base = f"http://127.0.0.1:{self.http_port}"
        self.tokens = tokens
        self.data_dir = os.path.join(workdir, "data")
        with open(os.path.join(workdir, "router.json5"), "w") as f:
            f.write(
                '{ mode: "router", listen: { endpoints: ["tcp/127.0.0.1:%d"] },'
                " scouting: { multicast: { enabled: false }, gossip: { enabled: false } } }"
                % self.zenoh_port
            )
        with open(os.path.join(workdir, "client.json5"), "w") as f:
            f.write(
                '{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:%d"] },'
                " scouting: { multicast: { enabled: false }, gossip: { enabled: false } } }"
                % self.zenoh_port
            )
        self.server = None
        self.bridge = None

    def start_server(self):
        env = {"QUILL_TOKENS": ",".join(self.tokens)} if self.tokens else {}
        self.server = Program(
            "server",
            ["quill-server", "serve", "--listen", f"127.0.0.1:{self.http_port}",
             "--data-dir", self.data_dir, "--zenoh", "router.json5"],
            self.workdir,
            env,
        )
        deadline = time.time() + 30
        while True:
            try:
                urllib.request.urlopen(self.base + "/healthz", timeout=2).read()
                return
            except (urllib.error.URLError, ConnectionError, OSError):
                check(self.server.process.poll() is None, "the server exited:\n" + self.server.log())
                check(time.time() < deadline, "the server never answered:\n" + self.server.log())
                time.sleep(0.1)

    def start_bridge(self):
        self.bridge = Program("bridge", ["quill-bridge", "run", "--sim", "--zenoh", "client.json5"], self.workdir)

    def api(self, method, path, body=None, token=None):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.base + path, data=data, method=method)
        if body is not None:
            request.add_header("Content-Type", "application/json")
        if token:
            request.add_header("Authorization", f"Bearer {token}")
        with urllib.request.urlopen(request, timeout=60) as response:
            text = response.read()
            return json.loads(text) if text else None

    def stop(self):
        for program in (self.bridge, self.server):
            if program:
                program.stop()


async def sheet_box(page):
    box = await page.get_by_label("sheet").bounding_box()
    check(abs(box["width"] - 600) < 0.01 and abs(box["height"] - 600) < 0.01, f"the sheet is {box}")
    return box


def to_page(box, xy):
    return box["x"] + xy[0] / BOX * box["width"], box["y"] + (1 - xy[1] / BOX) * box["height"]


async def wait_until(moment):
    while True:
        left = moment - time.perf_counter()
        if left <= 0:
            return
        await asyncio.sleep(min(left, 0.001) if left < 0.004 else left - 0.002)


def pen_pressure(i):
    """A pen's pressure at sample i of a stroke: varying, as a hand's does."""
    return round(0.45 + 0.35 * math.sin(i / 9.0), 4)


async def draw_demo(cdp, box, demo, pen=False):
    """Draws one demo, each sample at its own time, with the mouse or (`pen`) a pen with
    pressure; returns, per stroke, the samples' times (s, from the demo's first sample).

    The events go through Chromium's own input pipeline (`Input.dispatchMouseEvent`, which
    Playwright's mouse uses too), each stamped with its sample's time as a device stamps
    what it senses, and sent at that time without waiting for the browser to take the one
    before, as a real pen sends at its own rate. Chromium delivers pointer moves once per
    frame (60 Hz here), so samples at 100 Hz arrive coalesced: the page must read
    `getCoalescedEvents()` and their own time stamps to keep them all, at their times."""
    strokes = demo["strokes"]
    t0 = strokes[0]["t"][0]
    start = time.perf_counter() + 0.05
    epoch = time.time() + 0.05
    kind = {"pointerType": "pen"} if pen else {}

    def event(type_, xy, t, buttons, force=None):
        x, y = to_page(box, xy)
        body = {"type": type_, "x": x, "y": y, "button": "left", "buttons": buttons,
                "clickCount": 1, "timestamp": epoch + t - t0, **kind}
        if force is not None:
            body["force"] = force
        return cdp.send("Input.dispatchMouseEvent", body)

    times = []
    for stroke in strokes:
        xy = stroke.get("p") or stroke["xy"]
        t = stroke["t"]
        await wait_until(start + t[0] - t0)
        await event("mouseMoved", xy[0], t[0], 0)
        await event("mousePressed", xy[0], t[0], 1, pen_pressure(0) if pen else None)
        moves = []
        for i in range(1, len(t)):
            await wait_until(start + t[i] - t0)
            moves.append(asyncio.ensure_future(event("mouseMoved", xy[i], t[i], 1, pen_pressure(i) if pen else None)))
        await asyncio.gather(*moves)
        await event("mouseReleased", xy[-1], t[-1], 0)
        times.append([v - t0 for v in t])
    return times


async def message(page, selector="#errors"):
    return await page.locator(selector).inner_text()


async def demo_count(page):
    return int(await page.locator("#demos").get_attribute("data-count") or "0")


async def open_page(page, url):
    """Opens `url`; returns the time from the start of navigation to the skills listed, as
    the page measured it (ms), and as the test saw it, Playwright's round trips included."""
    started = time.perf_counter()
    await page.goto(url)
    await page.wait_for_selector('body[data-ready="true"]')
    seen = (time.perf_counter() - started) * 1e3
    return float(await page.locator("body").get_attribute("data-ready-ms")), seen


async def draw_and_learn(site, page, shipped):
    ready_ms = [await open_page(page, site.base + "/")]
    await page.get_by_label("Name").fill("永")
    await page.get_by_label("Glyph").fill("永")
    await page.get_by_role("button", name="Create skill").click()
    await page.wait_for_url("**/skills/*")
    skill = page.url.rsplit("/", 1)[1]
    # Page ready figures: the skill's own address, loaded afresh.
    for _ in range(5):
        ready_ms.append(await open_page(page, f"{site.base}/skills/{skill}"))
    page_side = [r[0] for r in ready_ms]
    test_side = [r[1] for r in ready_ms]
    FIGURES["page_ready_ms"] = {
        "runs": page_side,
        "median": statistics.median(page_side),
        "max": max(page_side),
        "seen_by_the_test": {"median": statistics.median(test_side), "max": max(test_side)},
    }
    check(max(page_side) <= 500, f"the page took {max(page_side):.0f} ms to list the skills")
    box = await sheet_box(page)

    sent = 0
    dispatch_times = []
    cdp = await page.context.new_cdp_session(page)
    for i, demo in enumerate(shipped["demos"]):
        # The second demo with a pen, whose pressure the page records.
        times = await draw_demo(cdp, box, demo, pen=(i == 1))
        dispatch_times.append(times)
        sent += sum(len(t) for t in times)
        await page.get_by_role("button", name="Finish demo").click()
        await expect(page.locator("#demos")).to_have_attribute("data-count", str(i + 1), timeout=10000)
        check(await message(page) == "", f"demo {i}: {await message(page)}")

    records = site.api("GET", f"/v1/skills/{skill}/demos")
    check(len(records) == 3, f"{len(records)} demos stored")
    stored = [site.api("GET", f"/v1/skills/{skill}/demos/{r['id']}") for r in records]
    recorded = sum(len(s["t"]) for d in stored for s in d["strokes"])
    worst_position = 0.0
    worst_time = 0.0
    worst_pressure = 0.0
    for d, (demo, back) in enumerate(zip(shipped["demos"], stored)):
        check(len(back["strokes"]) == len(demo["strokes"]), f"demo {d}: {len(back['strokes'])} strokes")
        for k, (stroke, kept, drawn_at) in enumerate(zip(demo["strokes"], back["strokes"], dispatch_times[d])):
            xy = stroke.get("p") or stroke["xy"]
            check(len(kept["t"]) == len(stroke["t"]), f"demo {d} stroke {k}: {len(kept['t'])} of {len(stroke['t'])} samples")
            for p, t_back, p_back, t_drawn in zip(xy, kept["t"], kept["p"], drawn_at):
                worst_position = max(worst_position, abs(p[0] - p_back[0]), abs(p[1] - p_back[1]))
                worst_time = max(worst_time, abs(t_drawn - t_back))
            if d == 1:
                check("pressure" in kept, f"demo {d} stroke {k}: the pen's pressure was not kept")
                for i, value in enumerate(kept["pressure"]):
                    worst_pressure = max(worst_pressure, abs(value - pen_pressure(i)))
            else:
                check("pressure" not in kept, f"demo {d} stroke {k}: a mouse has no pressure")
    FIGURES["samples"] = {"dispatched": sent, "recorded": recorded, "fraction": recorded / sent}
    FIGURES["drawn_against_stored"] = {
        "worst_position_mm": worst_position * 1e3,
        "worst_time_ms": worst_time * 1e3,
        "worst_pressure": worst_pressure,
    }
    check(worst_pressure <= 1e-3, f"pressure off by {worst_pressure}")
    check(recorded / sent >= 0.99, f"{recorded} samples recorded of {sent} dispatched")
    check(worst_position <= 0.5e-3, f"positions off by {worst_position * 1e3:.3f} mm")
    check(worst_time <= 0.020, f"times off by {worst_time * 1e3:.1f} ms")

    await page.get_by_role("button", name="Learn").click()
    await expect(page.locator("#learn-state")).to_have_text("succeeded", timeout=60000)
    await expect(page.locator("#model-summary")).to_contain_text("Learned from 3 demos")
    progress = page.locator("#learn-progress")
    check(await progress.get_attribute("max") not in (None, "1"), "the progress bar never learned its total")

    # The skill equals `quill learn` on the stored demos, `stats` aside.
    model = site.api("GET", f"/v1/skills/{skill}/model")
    with tempfile.TemporaryDirectory() as scratch:
        set_path = os.path.join(scratch, "stored.json")
        with open(set_path, "w") as f:
            json.dump({"name": "永", "demos": stored}, f)
        out = os.path.join(scratch, "cli.json")
        subprocess.run([os.path.join(BIN, "quill"), "learn", set_path, "--out", out, "-q"], check=True)
        with open(out) as f:
            cli = json.load(f)
    model.pop("stats")
    cli.pop("stats")
    check(model == cli, "the page's skill differs from `quill learn` on the stored demos")

    # The mean drawn on the page is the model's, within a pixel.
    worst_px = 0.0
    for k, stroke in enumerate(model["strokes"]):
        drawn = await page.locator(f'#layer-mean polyline[data-stroke="{k}"]').get_attribute("points")
        pixels = [tuple(map(float, p.split(","))) for p in drawn.split()]
        check(len(pixels) == len(stroke["gmr"]["mean"]), f"stroke {k}: {len(pixels)} points drawn")
        for (px, py), (x, y) in zip(pixels, stroke["gmr"]["mean"]):
            worst_px = max(worst_px, abs(px - x / BOX * 600), abs(py - (1 - y / BOX) * 600))
    FIGURES["mean_drawn_worst_px"] = worst_px
    check(worst_px <= 1.0, f"the drawn mean is {worst_px:.2f} px from gmr.mean")
    check(await page.locator("#layer-tube polygon").count() == len(model["strokes"]), "no variance tube")
    check(await page.locator("#layer-rollout polyline").count() == len(model["strokes"]), "no rollout")
    # The mixture components, on request: a plot per stroke and coordinate, an ellipse per
    # Gaussian and an axis per AcaG.
    await page.get_by_label("components", exact=True).check()
    mixtures = [m for stroke in model["strokes"] for m in stroke["mixtures"]]
    kinds = [c["kind"] for m in mixtures for c in m["components"]]
    await expect(page.locator("#components > svg")).to_have_count(len(mixtures))
    check(await page.locator("#components polygon.gaussian").count() == kinds.count("gaussian"), "Gaussians missing")
    check(await page.locator("#components polyline.acag").count() == kinds.count("acag"), "AcaG axes missing")
    await page.get_by_label("components", exact=True).uncheck()
    return skill, stored


async def write_on_robot(site, page, skill):
    # Slider previews, moved with the keyboard.
    scale = page.get_by_label("Scale")
    await scale.focus()
    trips = []
    for key in ["ArrowRight"] * 10 + ["ArrowLeft"] * 10:
        before = int(await page.locator("#preview-state").get_attribute("data-previews") or "0")
        await page.keyboard.press(key)
        await page.wait_for_function(
            "before => Number(document.getElementById('preview-state').dataset.previews ?? 0) > before",
            arg=before,
            timeout=10000,
        )
        trips.append(float(await page.locator("#preview-state").get_attribute("data-round-trip-ms")))
    await expect(page.locator("#layer-preview polyline")).to_have_count(5)
    FIGURES["preview_round_trip_ms"] = {"median": statistics.median(trips), "max": max(trips), "runs": len(trips)}
    check(statistics.median(trips) <= 100, f"a preview takes {statistics.median(trips):.0f} ms")
    check(float(await scale.input_value()) == 1.0, f"scale left at {await scale.input_value()}")

    await page.get_by_role("button", name="Refresh robots").click()
    await expect(page.get_by_label("robot", exact=True)).to_have_value("baxter-left", timeout=30000)
    await page.get_by_role("button", name="Send to robot").click()
    await expect(page.locator("#robot-status")).to_have_text("done", timeout=120000)
    samples = int(await page.locator("#layer-pen").get_attribute("data-samples") or "0")
    check(samples > 500, f"{samples} pen samples drawn")
    check(await page.locator("#layer-pen polyline").count() >= 5, "the pen trace has fewer than 5 strokes")
    presence = site.api("GET", "/v1/robots/baxter-left")
    check(presence["outcome"]["state"] == "done", f"{presence}")
    FIGURES["pen_samples_drawn"] = samples


def demo_csv(demo):
    rows = ["demo,stroke,t,x,y"]
    for k, stroke in enumerate(demo["strokes"]):
        for t, (x, y) in zip(stroke["t"], stroke.get("p") or stroke["xy"]):
            rows.append(f"d,{k},{t!r},{x!r},{y!r}")
    return "\n".join(rows) + "\n"


async def files(site, page, skill, shipped, stored_count):
    """A JSON demo dropped on the sheet and a CSV one picked with the file control are stored
    as they are; each can be deleted from the list."""
    one = json.dumps({"name": "永", "demos": [shipped["demos"][0]]})
    # Playwright has no native file drag: the drop event carries a real DataTransfer holding
    # a real File, dispatched on the sheet (the page's own handler reads it).
    transfer = await page.evaluate_handle(
        """text => { const d = new DataTransfer();
                     d.items.add(new File([text], 'one-demo.json', {type: 'application/json'}));
                     return d; }""",
        one,
    )
    await page.get_by_label("sheet").dispatch_event("drop", {"dataTransfer": transfer})
    await expect(page.locator("#demos")).to_have_attribute("data-count", str(stored_count + 1))
    await expect(page.locator("#messages")).to_contain_text("one-demo.json: 1 demo stored")
    dropped = site.api("GET", f"/v1/skills/{skill}/demos")[-1]
    back = site.api("GET", f"/v1/skills/{skill}/demos/{dropped['id']}")
    check(back["strokes"][2]["p"] == shipped["demos"][0]["strokes"][2].get("p", shipped["demos"][0]["strokes"][2].get("xy")),
          "the dropped demo was not stored as it is")
    await page.get_by_role("button", name=f"Delete demo {stored_count + 1}").click()
    await expect(page.locator("#demos")).to_have_attribute("data-count", str(stored_count))

    with tempfile.TemporaryDirectory() as scratch:
        path = os.path.join(scratch, "one-demo.csv")
        with open(path, "w") as f:
            f.write(demo_csv(shipped["demos"][1]))
        await page.get_by_label("Upload demo file").set_input_files(path)
        # Inside the block: the page reads the file after the change event, so it must
        # still be there then.
        await expect(page.locator("#demos")).to_have_attribute("data-count", str(stored_count + 1))
        await expect(page.locator("#messages")).to_contain_text("one-demo.csv: 1 demo stored")
    await page.get_by_role("button", name=f"Delete demo {stored_count + 1}").click()
    await expect(page.locator("#demos")).to_have_attribute("data-count", str(stored_count))
    check(len(site.api("GET", f"/v1/skills/{skill}/demos")) == stored_count, "a deleted demo is still stored")


async def bad_input(site, page, skill, stored_count):
    box = await sheet_box(page)
    # A tap.
    await page.mouse.click(*to_page(box, (0.05, 0.05)))
    await page.get_by_role("button", name="Finish demo").click()
    await expect(page.locator("#errors")).to_contain_text("at least 8 are needed per stroke")
    await page.get_by_role("button", name="Discard drawing").click()
    FIGURES["messages"] = {"tap": await message(page)}
    # A pen held still: samples, but no motion.
    await page.mouse.move(*to_page(box, (0.04, 0.06)))
    await page.mouse.down()
    for _ in range(12):
        await page.mouse.move(*to_page(box, (0.04, 0.06)))
        await asyncio.sleep(0.01)
    await page.mouse.up()
    await page.get_by_role("button", name="Finish demo").click()
    await expect(page.locator("#errors")).to_contain_text("the pen does not move")
    FIGURES["messages"]["held_still"] = await message(page)
    await page.get_by_role("button", name="Discard drawing").click()
    # One stroke where the skill's demos have five.
    await page.mouse.move(*to_page(box, (0.02, 0.02)))
    await page.mouse.down()
    for i in range(1, 30):
        await page.mouse.move(*to_page(box, (0.02 + 0.002 * i, 0.02 + 0.001 * i)))
        await asyncio.sleep(0.005)
    await page.mouse.up()
    await page.get_by_role("button", name="Finish demo").click()
    await expect(page.locator("#errors")).to_contain_text("The demo was refused")
    await expect(page.locator("#errors")).to_contain_text("strokes")
    check(await demo_count(page) == stored_count, "a refused demo changed the list")
    FIGURES["messages"]["wrong_stroke_count"] = await message(page)
    # The server stops while a demo waits to be sent.
    site.server.stop()
    await page.get_by_role("button", name="Finish demo").click()
    await expect(page.locator("#errors")).to_contain_text("the server did not answer")
    FIGURES["messages"]["server_stopped"] = await message(page)
    check("drawing: 1 stroke, " in await page.locator("#drawing-state").inner_text(), "the drawing was lost")
    site.start_server()
    await open_page(page, f"{site.base}/skills/{skill}")
    await expect(page.locator("#demos")).to_have_attribute("data-count", str(stored_count))
    await expect(page.locator("#model-summary")).to_contain_text("Learned from 3 demos")


async def tokens(workdir, browser):
    site = Site(workdir, tokens=["rw:studio-writer", "ro:studio-reader"])
    site.start_server()
    try:
        skill = site.api("POST", "/v1/skills", {"name": "人"}, token="studio-writer")["id"]
        page = await browser.new_page(viewport={"width": 1500, "height": 1100})
        await page.goto(site.base + "/")
        await expect(page.locator("#welcome-error")).to_contain_text("Enter the API token")
        await page.get_by_label("API token").fill("studio-reader")
        # Leaving the field commits the token (a change event).
        await page.get_by_label("API token").press("Tab")
        await expect(page.locator("#skills")).to_have_attribute("data-count", "1")
        await page.get_by_role("link", name="人").click()
        await page.wait_for_url(f"**/skills/{skill}")
        box = await sheet_box(page)
        await page.mouse.move(*to_page(box, (0.02, 0.05)))
        await page.mouse.down()
        for i in range(1, 20):
            await page.mouse.move(*to_page(box, (0.02 + 0.003 * i, 0.05)))
            await asyncio.sleep(0.005)
        await page.mouse.up()
        await page.get_by_role("button", name="Finish demo").click()
        await expect(page.locator("#errors")).to_contain_text("this token may only read")
        check(site.api("GET", f"/v1/skills/{skill}/demos", token="studio-writer") == [], "a reader taught")
        FIGURES["messages"]["read_only"] = await message(page)
        await page.close()
    finally:
        site.stop()


def page_weight(base):
    total = 0
    for path in ["/", "/studio/studio.js", "/studio/studio.css"]:
        total += len(urllib.request.urlopen(base + path).read())
    return total


async def main():
    with open(os.path.join(ROOT, "data", "u6c38_n3.json")) as f:
        shipped = json.load(f)
    workdir = tempfile.mkdtemp(prefix="quill-studio-")
    site = Site(os.path.join(workdir, "site"))
    site.start_server()
    site.start_bridge()
    try:
        async with async_playwright() as p:
            browser = await p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            page = await browser.new_page(viewport={"width": 1500, "height": 1100})
            problems = []
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
            page.on("request", lambda r: problems.append(f"another host: {r.url}") if not r.url.startswith(site.base) and not r.url.startswith("blob:") else None)
            skill, stored = await draw_and_learn(site, page, shipped)
            await write_on_robot(site, page, skill)
            await page.screenshot(path=os.path.join(OUT, "studio.png"), full_page=True)
            FIGURES["page_weight_bytes"] = page_weight(site.base)
            await files(site, page, skill, shipped, len(stored))
            await bad_input(site, page, skill, len(stored))
            # The stopped server's failed requests are expected; nothing else is.
            unexpected = [m for m in problems if "Failed to load resource" not in m and "request failed" not in m and "Failed to fetch" not in m]
            check(not unexpected, f"the page logged errors or reached another host: {unexpected}")
            await page.close()
            await tokens(os.path.join(workdir, "guarded"), browser)
            await browser.close()
    except Exception:
        for program in (site.server, site.bridge):
            if program:
                sys.stderr.write(f"--- {program.name} log:\n{program.log()[-4000:]}\n")
        raise
    finally:
        site.stop()
    with open(os.path.join(OUT, "studio.json"), "w") as f:
        json.dump(FIGURES, f, indent=2, ensure_ascii=False)
    print(json.dumps(FIGURES, indent=2, ensure_ascii=False))


if __name__ == "__main__":
    asyncio.run(main())
