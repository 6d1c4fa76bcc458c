"""The export on real bakes: atlas frames against the asset's crops, sprite.json against its schema,
and the web player in headless Chromium against ``peopletex render``, frame by frame and event by
event.

For each asset: ``export_sprite`` into a temporary folder; every atlas region compared with the
asset's crop (alpha equal, colour's largest difference where alpha > 0); the page served from
127.0.0.1 and played with a fixed seed in random mode, two playable actions performed, ``--frames``
frames read back from its canvas; ``peopletex render`` of the same sprite; the frames' largest and
mean difference in levels, the pixels more than 3 levels off, the two event logs compared, and
any page error. Needs Debian's chromium (/usr/bin/chromium) and the playwright package.

Usage: python bench/export_real.py ASSET.ptex [...] [--frames N] [--size WxH] [--seed S]
"""

from __future__ import annotations

import argparse
import base64
import functools
import http.server
import json
import os
import tempfile
import threading
import time

import cv2
import numpy as np

from peopletex.asset_format import load
from peopletex.export import export_sprite
from peopletex.export.schema_check import validate
from peopletex.runtime.gl_context import headless_context
from peopletex.runtime.morph_params import premultiply
from peopletex.runtime.offline import render

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("assets", nargs="+")
ap.add_argument("--frames", type=int, default=120)
ap.add_argument("--size", default="640x360")
ap.add_argument("--seed", type=int, default=5)
args = ap.parse_args()
W, H = (int(v) for v in args.size.split("x"))


class Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *a):
        pass


from playwright.sync_api import sync_playwright

with sync_playwright() as pw, headless_context() as gl:
    browser = pw.chromium.launch(executable_path="/usr/bin/chromium",
                                 args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"])
    for path in args.assets:
        name = os.path.basename(path)
        tmp = tempfile.mkdtemp(prefix="ptx-real-")
        out = os.path.join(tmp, "out")
        with load(path) as a:
            t0 = time.time()
            r = export_sprite(a, out)
            t_export = time.time() - t0
            doc = json.load(open(os.path.join(out, "sprite.json")))
            validate(doc)
            pages = [cv2.imread(os.path.join(out, p["image"]), cv2.IMREAD_UNCHANGED)[..., [2, 1, 0, 3]]
                     for p in doc["atlases"]]
            worst_crop = 0
            for i, reg in enumerate(doc["atlasRegion"]):
                if reg is None:
                    continue
                p, x, y, w, h = reg
                got = pages[p][y:y + h, x:x + w].astype(int)
                want = np.asarray(a.frame(i)).astype(int)
                assert got.shape == want.shape and (got[..., 3] == want[..., 3]).all(), (name, i)
                live = want[..., 3] > 0
                if live.any():
                    worst_crop = max(worst_crop, int(np.abs(got[..., :3] - want[..., :3])[live].max()))
            perform = [x for x in doc["actions"] if x["playable"]][:2]
            perform = [x["name"] for x in perform]
            srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=out))
            th = threading.Thread(target=srv.serve_forever, daemon=True)
            th.start()
            page = browser.new_page()
            problems = []
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.goto(f"http://127.0.0.1:{srv.server_port}/index.html?test=1&size={W}x{H}")
            page.wait_for_selector("body[data-ready]", timeout=120_000)
            t0 = time.time()
            got = page.evaluate("(a) => window.peopletex.play(a)",
                                {"seed": args.seed, "random": True, "perform": perform, "frames": args.frames})
            t_page = time.time() - t0
            page.close()
            srv.shutdown()
            srv.server_close()
            t0 = time.time()
            res = render(a, os.path.join(tmp, "py", "%05d.png"), perform=perform, seconds=args.frames / a.fps,
                         size=(W, H), seed=args.seed, random=True, ctx=gl, progress=False)
            t_render = time.time() - t0
            ev_py = [(e.kind, e.action, e.frame, round(e.time, 9), e.src, e.dst, e.via) for e in res.events]
            ev_js = [(e["kind"], e["action"], e["frame"], round(e["time"], 9), e["src"], e["dst"], e["via"])
                     for e in got["events"]]
            worst, mean, morphs = 0, 0.0, res.morph_frames
            big = 0
            for k in range(args.frames):
                png = cv2.imread(os.path.join(tmp, "py", f"{k:05d}.png"), cv2.IMREAD_UNCHANGED)[..., [2, 1, 0, 3]]
                want = premultiply(np.ascontiguousarray(png)).astype(int)
                px = np.frombuffer(base64.b64decode(got["frames"][k]), np.uint8).reshape(H, W, 4).astype(int)
                d = np.abs(px - want)
                worst = max(worst, int(d.max()))
                big += int((d.max(axis=2) > 3).sum())
                mean += float(d.mean()) / args.frames
            print(f"{name}: {a.frame_count} frames, {len(a.transitions)} transitions; pages {r.pages}; "
                  f"atlas vs crops worst {worst_crop} levels; export {t_export:.1f} s; "
                  f"page vs render over {args.frames} frames at {W}x{H} ({morphs} morphing): worst {worst} levels, "
                  f"mean {mean:.4f}, pixels over 3 levels {big}; events {len(ev_js)} page, {len(ev_py)} render, "
                  f"equal {ev_js == ev_py}; page errors {problems}; page {t_page:.1f} s, render {t_render:.1f} s",
                  flush=True)
    browser.close()
