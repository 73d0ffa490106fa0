#!/usr/bin/python3
"""Drives stagecapd's web monitor in a real browser (headless Chromium).

    monitor_browser_check.py --url http://127.0.0.1:P/ --stream tcp://127.0.0.1:Q \
        --proto proto/stagecap.proto --screenshot OUT.png --cameras N

Checks, printing one line each, exit 1 on the first failure:
- the page loads without console errors (warnings are printed, not failed);
- every camera panel shows an image (naturalWidth > 0) that changes over time
  (two thumbnails a second apart differ);
- the neck position the page shows (body's data-neck, data-frame) equals the
  ZeroMQ stream's for the same frame (a subscriber of our own records every
  message; the page rounds to 0.1 mm);
- the Record button starts and stops a recording (the page's status says so);
  the folder it names is printed for the shell test to open.
Writes a screenshot of the page.
"""
import argparse
import importlib
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import zmq
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By


def fail(msg):
    print("FAIL:", msg, flush=True)
    sys.exit(1)


def bindings(proto):
    out = tempfile.mkdtemp(prefix="stagecap_pb_")
    subprocess.run(["protoc", f"--proto_path={os.path.dirname(proto)}", f"--python_out={out}",
                    proto], check=True)
    sys.path.insert(0, out)
    return importlib.import_module("stagecap_pb2")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--stream", required=True)
    ap.add_argument("--proto", required=True)
    ap.add_argument("--screenshot", required=True)
    ap.add_argument("--cameras", type=int, required=True)
    a = ap.parse_args()

    pb = bindings(os.path.abspath(a.proto))
    necks = {}  # frame -> list of neck positions streamed
    stop = threading.Event()

    def subscribe():
        sock = zmq.Context.instance().socket(zmq.SUB)
        sock.setsockopt(zmq.SUBSCRIBE, b"")
        sock.connect(a.stream)
        while not stop.is_set():
            if not sock.poll(100):
                continue
            _, data = sock.recv_multipart()
            m = pb.StreamMessage()
            m.ParseFromString(data)
            if m.HasField("frame") and len(m.frame.canonical) > 3:
                n = m.frame.canonical[3]
                necks.setdefault(m.frame.frame, []).append((n.x, n.y, n.z))
        sock.close(0)

    sub = threading.Thread(target=subscribe, daemon=True)
    sub.start()

    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,900",
                "--disable-dev-shm-usage", "--no-first-run"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        driver.get(a.url)
        t0 = time.time()
        while time.time() - t0 < 30:
            if int(driver.find_element(By.TAG_NAME, "body").get_attribute("data-thumbs") or 0) > 0:
                break
            time.sleep(0.2)
        else:
            fail("no thumbnails in the page after 30 s")
        time.sleep(1.0)
        imgs = driver.find_elements(By.CSS_SELECTOR, ".cam img.photo")
        if len(imgs) != a.cameras:
            fail(f"{len(imgs)} camera panels, expected {a.cameras}")
        # Every panel's first image (a loaded machine fetches them slowly).
        t0 = time.time()
        while True:
            widths = [driver.execute_script("return arguments[0].naturalWidth", i) for i in imgs]
            if min(widths) > 0 or time.time() - t0 > 10:
                break
            time.sleep(0.2)
        if min(widths) <= 0:
            fail(f"a camera panel shows no image: natural widths {widths}")
        print(f"monitor page: {len(imgs)} camera panels with images {widths} px wide", flush=True)
        # The sequence the page shows first, then the bytes the server holds:
        # the server may already hold a newer thumbnail than the page shows, so
        # poll until both the page's sequence and the server's bytes have moved
        # on, within 3 s (longer for a sanitizer build's daemon,
        # STAGECAP_TEST_TIME_SCALE, which publishes a frame every second or two).
        seq0 = [i.get_attribute("data-seq") for i in imgs]
        first = [urllib.request.urlopen(i.get_attribute("src")).read() for i in imgs]
        wait_s = 3.0 * float(os.environ.get("STAGECAP_TEST_TIME_SCALE", "1"))
        t1 = time.time()
        while True:
            time.sleep(0.25)
            seq1 = [i.get_attribute("data-seq") for i in imgs]
            second = [urllib.request.urlopen(i.get_attribute("src")).read() for i in imgs]
            moved = all(s0 != s1 for s0, s1 in zip(seq0, seq1))
            differ = all(x != y for x, y in zip(first, second))
            if (moved and differ) or time.time() - t1 >= wait_s:
                break
        if not moved:
            fail(f"thumbnails did not change: sequences {seq0} -> {seq1}")
        if not differ:
            fail(f"a camera's image bytes did not change in {wait_s:.1f} s")
        print(f"monitor page: thumbnails changed (sequence {seq0[0]} -> {seq1[0]}, bytes differ)",
              flush=True)

        # The neck the page shows against the stream's for that frame.
        matched = 0
        for _ in range(5):
            # One read of both (a frame event may come between two reads).
            frame, neck = driver.execute_script(
                "return [document.body.dataset.frame, document.body.dataset.neck]")
            time.sleep(0.3)  # the subscriber has that message by now
            if not neck:
                continue
            p = [float(x) for x in neck.split(",")]
            cands = necks.get(int(frame), [])
            if not cands:
                fail(f"frame {frame}: the page shows it, the stream never sent it")
            d = min(max(abs(x - y) for x, y in zip(p, c)) for c in cands)
            if d > 1.5e-4:
                fail(f"frame {frame}: page neck {p} vs stream {cands} (off by {d:.5f} m)")
            matched += 1
            print(f"monitor page: frame {frame} neck {p} = the stream's (within {d * 1000:.3f} mm)",
                  flush=True)
            time.sleep(0.4)
        if matched < 3:
            fail(f"only {matched} neck readings")

        rec = driver.find_element(By.ID, "record")
        rec.click()
        t0 = time.time()
        while "Stop" not in rec.text:
            if time.time() - t0 > 10:
                fail(f"the Record button did not start a recording: '{rec.text}', "
                     f"{driver.find_element(By.ID, 'msg').text}")
            time.sleep(0.1)
        time.sleep(2.0)
        recording = driver.find_element(By.ID, "recording").text
        driver.save_screenshot(a.screenshot)
        rec.click()
        t0 = time.time()
        while "Stop" in rec.text:
            if time.time() - t0 > 10:
                fail("the Record button did not stop the recording")
            time.sleep(0.1)
        print(f"monitor page: {recording.strip()} (started and stopped with the button)")
        print("RECORDED_DIR " + recording.replace("recording to ", "").strip(), flush=True)

        logs = driver.get_log("browser")
        errors = [l for l in logs if l["level"] == "SEVERE"]
        for l in logs:
            if l["level"] != "SEVERE":
                print("console:", l["level"], l["message"])
        if errors:
            fail(f"console errors: {errors}")
        print(f"monitor page: no console errors ({len(logs)} console messages)")
        print(f"monitor page: screenshot {a.screenshot}")
    finally:
        driver.quit()
        stop.set()
    print("monitor browser check: OK")


if __name__ == "__main__":
    main()
