"""Shared by tests/browser/test_viewer.py and bench/view_bench.py: start `fwvr view`, open the page
in headless Chromium (Debian's chromium + chromium-driver, python3-selenium), drag on the canvas."""
import queue
import re
import shutil
import subprocess
import sys
import threading
import time

SKIP = 77  # CTest's SKIP_RETURN_CODE for this test


def skip(message):
    print("SKIP: " + message)
    sys.exit(SKIP)


def start_viewer(cli, args, timeout=120):
    """Runs `fwvr view ARGS --port 0`; returns (process, url, lines) once it prints `open http://...`."""
    proc = subprocess.Popen([cli, "view", *args, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(l) for l in proc.stdout], daemon=True).start()
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            line = lines.get(timeout=1)
        except queue.Empty:
            if proc.poll() is not None:
                raise RuntimeError("fwvr view exited with %d before printing its URL" % proc.returncode)
            continue
        m = re.match(r"open (http://\S+/)", line)
        if m:
            return proc, m.group(1), lines
    proc.kill()
    raise RuntimeError("fwvr view printed no URL within %d s" % timeout)


def require_browser():
    """(chromium, chromedriver) paths; skips (exit 77) when Chromium, chromedriver or Selenium is missing."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        skip("python3-selenium is not installed (scripts/install-deps.sh installs it)")
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not chromium or not driver:
        skip("no Chromium/chromedriver on PATH (Debian packages chromium, chromium-driver)")
    return chromium, driver


def open_browser(url, size=(1000, 720)):
    """Headless Chromium (--no-sandbox: CI runs as root) on the page."""
    chromium, driver = require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=%d,%d" % size]:
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    drv.get(url)
    return drv


def wait_for(drv, script, timeout=60, poll=0.05):
    """Polls a JS expression until it is truthy; returns its value."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        v = drv.execute_script("return " + script)
        if v:
            return v
        time.sleep(poll)
    raise AssertionError("timed out waiting for: " + script)


def drag(drv, steps, dx, dy, step_ms=16):
    """Presses on the canvas centre, moves `steps` times by (dx, dy) pixels over step_ms each, releases."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    canvas = drv.find_element(By.ID, "view")
    chain = ActionChains(drv, duration=step_ms).move_to_element(canvas).click_and_hold()
    for _ in range(steps):
        chain = chain.move_by_offset(dx, dy)
    chain.release().perform()
