#!/usr/bin/python3
"""Headless Chromium for tests/test_report.py (Debian's chromium, chromium-driver and
python3-selenium; tools/setup.sh's CYCLO_TEST_PACKAGES): a browser that never reaches the
network and records every console message and network request of a page.

As a command, a screenshot of a page (the README's picture of a report):
  /usr/bin/python3 tests/browser.py report.html shot.png [--width 1280 --height 1500]"""
import argparse
import json
import os
import shutil
import tempfile

CHROMEDRIVER = "/usr/bin/chromedriver"
# Headless, as root (--no-sandbox), and quiet: without the background-networking flags
# Chromium connects to Google's services at start (this machine has no network).
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--disable-extensions", "--no-default-browser-check",
         "--disable-dev-shm-usage", "--hide-scrollbars", "--force-device-scale-factor=1"]


class Browser:
    def __init__(self, width=1280, height=900):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        self.profile = tempfile.mkdtemp(prefix="cyclo-chromium-")
        options = webdriver.ChromeOptions()
        for flag in FLAGS + [f"--user-data-dir={self.profile}", f"--window-size={width},{height}"]:
            options.add_argument(flag)
        options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
        # An explicit driver: Selenium would otherwise look for one on the network.
        self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        self.resize(width, height)

    def resize(self, width, height):
        """The viewport (not the window) width x height CSS pixels."""
        self.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
            "width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600})

    def open(self, path):
        self.driver.get("file://" + os.path.abspath(path))
        return self

    def js(self, script, *args):
        return self.driver.execute_script(script, *args)

    def console(self):
        """The console messages since the last call: dicts with level and message."""
        return self.driver.get_log("browser")

    def requests(self):
        """URLs of every request the page made since the last call (network log)."""
        urls = []
        for entry in self.driver.get_log("performance"):
            message = json.loads(entry["message"])["message"]
            if message["method"] == "Network.requestWillBeSent":
                urls.append(message["params"]["request"]["url"])
        return urls

    def screenshot(self, path=None):
        png = self.driver.get_screenshot_as_png()
        if path:
            with open(path, "wb") as f:
                f.write(png)
        return png

    def close(self):
        try:
            self.driver.quit()
        finally:
            shutil.rmtree(self.profile, ignore_errors=True)


def main():
    p = argparse.ArgumentParser(description="a screenshot of a page in headless Chromium")
    p.add_argument("page")
    p.add_argument("png")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=1500)
    a = p.parse_args()
    b = Browser(a.width, a.height)
    try:
        b.open(a.page).screenshot(a.png)
    finally:
        b.close()
    print(f"browser: wrote {a.png}")


if __name__ == "__main__":
    main()
