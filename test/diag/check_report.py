#!/usr/bin/python3
"""Checks a diagnostics report (diag/report.h) in headless Chromium; stdlib only.

usage: check_report.py REPORT.html [--screenshot OUT.png] [--chromium PATH] [--timeout S]

1. Static: every src/href of the HTML is relative and names a file below the report's
   directory (or an id on the page); no resource is loaded from the network.
2. Browser: a copy of the report's directory gets a copy of the HTML with a small script that,
   after window load (and each <video>'s loadedmetadata / error, or a timeout), records into
   <pre id="muvla-verdict"> whether every <img> decoded (naturalWidth > 0), every <video> has
   metadata (no error, readyState >= 1, videoWidth > 0), every inline SVG figure has
   data-empty != "true" and data-marks > 0, and which elements failed to load. Chromium dumps
   the DOM (--dump-dom) and the verdict is read back; console messages and uncaught errors
   come from Chromium's stderr (this Chromium logs every console call, whatever its level, as
   `INFO:CONSOLE:<line>] "<message>", source: <url> (<line>)`; the report has no scripts of its
   own, so any console message is a fault).
3. --screenshot: a PNG of the original report, 1280 px wide, as tall as the page (capped).

Exit status: 0 when all checks pass; 1 naming every broken image / video / link, console
error and empty figure; 2 when the check itself cannot run (no Chromium, it crashed or hung).
"""

import argparse
import html
import html.parser
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import urllib.parse

VERDICT_ID = "muvla-verdict"
VIDEO_WAIT_MS = 8000

# Runs in the page copy (never in the report itself). Resource failures are caught in the
# capture phase (error events of <img>/<video>/<script> do not bubble).
PROBE = r"""<script>
(function () {
  var loadErrors = [];
  window.addEventListener('error', function (e) {
    var t = e.target;
    if (t && t !== window && t.tagName) {
      loadErrors.push({tag: t.tagName.toLowerCase(),
                       src: t.getAttribute('src') || t.getAttribute('href') || ''});
    }
  }, true);
  function waitVideo(v) {
    return new Promise(function (resolve) {
      if (v.readyState >= 1 || v.error) { resolve(); return; }
      var done = false;
      function finish() { if (!done) { done = true; resolve(); } }
      v.addEventListener('loadedmetadata', finish);
      v.addEventListener('error', finish);
      setTimeout(finish, %(wait)d);
      if (v.networkState === 0) v.load();
    });
  }
  window.addEventListener('load', function () {
    var videos = Array.prototype.slice.call(document.querySelectorAll('video'));
    Promise.all(videos.map(waitVideo)).then(function () {
      var out = {images: [], videos: [], figures: [], load_errors: loadErrors,
                 height: Math.max(document.documentElement.scrollHeight,
                                  document.body ? document.body.scrollHeight : 0)};
      document.querySelectorAll('img').forEach(function (img) {
        out.images.push({src: img.getAttribute('src') || '', complete: img.complete,
                         width: img.naturalWidth});
      });
      videos.forEach(function (v) {
        out.videos.push({src: v.getAttribute('src') || v.currentSrc || '',
                         error: v.error ? (v.error.code + ' ' + (v.error.message || '')) : null,
                         ready: v.readyState, width: v.videoWidth});
      });
      document.querySelectorAll('figure').forEach(function (fig, i) {
        var cap = fig.querySelector('figcaption');
        var svg = fig.querySelector(':scope > svg');
        var item = {index: i + 1, caption: cap ? cap.textContent : '',
                    kind: svg ? 'svg' : fig.querySelector('img') ? 'img' :
                          fig.querySelector('video') ? 'video' : 'none'};
        if (svg) {
          var t = svg.querySelector('title');
          item.title = svg.getAttribute('aria-label') || (t ? t.textContent : '');
          item.empty = svg.getAttribute('data-empty');
          item.marks = svg.getAttribute('data-marks');
          var r = svg.getBoundingClientRect();
          item.width = r.width;
          item.height = r.height;
        }
        out.figures.push(item);
      });
      var pre = document.createElement('pre');
      pre.id = '%(id)s';
      pre.textContent = JSON.stringify(out);
      document.body.appendChild(pre);
    });
  });
})();
</script>
""" % {"wait": VIDEO_WAIT_MS, "id": VERDICT_ID}

CONSOLE_RE = re.compile(r':CONSOLE(?::\d+)?\]\s*(.*)$')
# other stderr lines that mean the page had a problem
PAGE_FAULT_RE = re.compile(r'(Uncaught|Failed to load resource|net::ERR_)')


class Infra(Exception):
    """The check itself could not run."""


def run_chromium(chromium, args, url, timeout, user_data_dir):
    cmd = [chromium, "--headless=new", "--no-sandbox", "--disable-gpu",
           "--allow-file-access-from-files", "--no-first-run", "--no-default-browser-check",
           "--disable-extensions", "--mute-audio", "--enable-logging=stderr", "--v=0",
           "--user-data-dir=" + user_data_dir] + args + [url]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate()
        raise Infra("chromium did not finish within %d s: %s" % (timeout, " ".join(cmd)))
    if proc.returncode != 0:
        raise Infra("chromium exited with %d: %s\n%s" % (proc.returncode, " ".join(cmd),
                                                         err.decode("utf-8", "replace")[-3000:]))
    return out.decode("utf-8", "replace"), err.decode("utf-8", "replace")


class RefParser(html.parser.HTMLParser):
    """Collects src / href references and element ids."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.refs = []  # (tag, attribute, value)
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if value is None:
                continue
            if name == "id":
                self.ids.add(value)
            if name in ("src", "href", "poster") or (name == "xlink:href"):
                self.refs.append((tag, name, value))

    handle_startendtag = handle_starttag


def static_checks(report_path, text):
    problems = []
    parser = RefParser()
    parser.feed(text)
    root = os.path.dirname(os.path.abspath(report_path))
    missing = {}  # path -> the elements naming it, in order
    for tag, attr, value in parser.refs:
        if value.startswith("#"):
            if value[1:] not in parser.ids:
                problems.append("broken anchor: <%s %s=\"%s\"> (no element with that id)"
                                % (tag, attr, value))
            continue
        parsed = urllib.parse.urlsplit(value)
        if parsed.scheme or parsed.netloc or value.startswith("/"):
            if tag == "a" and attr == "href" and parsed.scheme in ("http", "https", "mailto"):
                continue  # a plain link: not loaded, and fine offline
            problems.append("not a relative path: <%s %s=\"%s\">" % (tag, attr, value))
            continue
        rel = urllib.parse.unquote(parsed.path)
        full = os.path.normpath(os.path.join(root, rel))
        if not (full + os.sep).startswith(root + os.sep) and full != root:
            problems.append("path outside the report's directory: <%s %s=\"%s\">"
                            % (tag, attr, value))
        elif not os.path.isfile(full):
            missing.setdefault(value, []).append("<%s %s>" % (tag, attr))
    for value, where in missing.items():
        problems.append("missing file: %s (%s)" % (value, ", ".join(where)))
    lowered = text.lower()
    for needle in ("<link ", "@import", "url(http", "url(//", "<script"):
        if needle in lowered:
            problems.append("report is not self-contained / script-free: contains '%s'" % needle)
    return problems


def inject(text):
    """The page with the probe; and the line the probe starts on (1-based)."""
    m = re.search(r"<head[^>]*>", text, re.I) or re.search(r"<html[^>]*>", text, re.I)
    at = m.end() if m else 0
    return text[:at] + PROBE + text[at:], text[:at].count("\n") + 1


def browser_checks(verdict):
    problems = []
    for img in verdict["images"]:
        if not img["complete"] or img["width"] <= 0:
            problems.append("broken image: %s (complete=%s, naturalWidth=%d)"
                            % (img["src"], img["complete"], img["width"]))
    for v in verdict["videos"]:
        if v["error"] or v["ready"] < 1 or v["width"] <= 0:
            problems.append("broken video: %s (error=%s, readyState=%d, videoWidth=%d)"
                            % (v["src"], v["error"], v["ready"], v["width"]))
    for e in verdict["load_errors"]:
        if e["tag"] in ("img", "video", "source"):
            continue  # named above
        problems.append("failed to load: <%s> %s" % (e["tag"], e["src"]))
    for f in verdict["figures"]:
        if f["kind"] == "none":
            problems.append("figure %d has no svg, img or video (%s)" % (f["index"], f["caption"]))
        if f["kind"] != "svg":
            continue
        name = f.get("title") or f["caption"] or "(untitled)"
        marks = int(f["marks"]) if (f["marks"] or "").isdigit() else 0
        if f["empty"] == "true" or marks <= 0:
            problems.append("empty figure %d: '%s' (data-empty=%s, data-marks=%s)"
                            % (f["index"], name, f["empty"], f["marks"]))
        elif f["width"] <= 0 or f["height"] <= 0:
            problems.append("figure %d '%s' is not displayed (%.0fx%.0f px)"
                            % (f["index"], name, f["width"], f["height"]))
    return problems


def console_messages(stderr, probe_url, report, probe_line):
    """Console lines, with the probe page's URL and line numbers mapped back to the report."""
    shift = PROBE.count("\n")
    source_re = re.compile(re.escape(probe_url) + r" \((\d+)\)")

    def to_report(m):
        line = int(m.group(1))
        return "%s (line %d)" % (report, line - shift if line > probe_line else line)

    found = []
    for line in stderr.splitlines():
        m = CONSOLE_RE.search(line)
        if m:
            found.append("console: " + source_re.sub(to_report, m.group(1)))
        elif PAGE_FAULT_RE.search(line):
            found.append("chromium: " + line.strip())
    return found


def check(args):
    report = os.path.abspath(args.report)
    if not os.path.isfile(report):
        raise Infra("no report at %s" % report)
    if not (os.path.isfile(args.chromium) and os.access(args.chromium, os.X_OK)):
        raise Infra("no chromium at %s (--chromium PATH)" % args.chromium)
    with open(report, encoding="utf-8") as f:
        text = f.read()
    problems = static_checks(report, text)

    with tempfile.TemporaryDirectory(prefix="muvla_check_report_") as tmp:
        site = os.path.join(tmp, "site")
        shutil.copytree(os.path.dirname(report), site, symlinks=False)
        probe_page = os.path.join(site, ".muvla_probe_" + os.path.basename(report))
        probed, probe_line = inject(text)
        with open(probe_page, "w", encoding="utf-8") as f:
            f.write(probed)
        probe_url = "file://" + urllib.parse.quote(probe_page)
        dom, stderr = run_chromium(
            args.chromium, ["--virtual-time-budget=%d" % args.budget_ms, "--dump-dom"],
            probe_url, args.timeout, os.path.join(tmp, "profile-dom"))
        m = re.search(r'<pre id="%s">(.*?)</pre>' % VERDICT_ID, dom, re.S)
        if not m:
            problems.append("the page did not finish loading within the virtual time budget "
                            "(%d ms): no verdict in the dumped DOM" % args.budget_ms)
            verdict = None
        else:
            verdict = json.loads(html.unescape(m.group(1)))
            problems += browser_checks(verdict)
        problems += console_messages(stderr, probe_url, args.report, probe_line)

        if args.screenshot:
            height = 4000
            if verdict and verdict.get("height"):
                height = max(800, min(16000, int(verdict["height"]) + 16))
            out = os.path.abspath(args.screenshot)
            if os.path.exists(out):
                os.remove(out)
            run_chromium(args.chromium,
                         ["--hide-scrollbars", "--window-size=1280,%d" % height,
                          "--virtual-time-budget=%d" % args.budget_ms, "--screenshot=" + out],
                         "file://" + urllib.parse.quote(report), args.timeout,
                         os.path.join(tmp, "profile-shot"))
            head = b""
            if os.path.exists(out):
                with open(out, "rb") as f:
                    head = f.read(8)
            if head != b"\x89PNG\r\n\x1a\n":
                raise Infra("chromium wrote no PNG screenshot at %s" % out)
    summary = ""
    if verdict:
        summary = "%d figures, %d images, %d videos" % (
            len(verdict["figures"]), len(verdict["images"]), len(verdict["videos"]))
    return problems, summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report")
    ap.add_argument("--screenshot", help="write a PNG of the report here")
    ap.add_argument("--chromium", default=os.environ.get("CHROMIUM", "/usr/bin/chromium"))
    ap.add_argument("--timeout", type=int, default=120, help="seconds per Chromium run")
    ap.add_argument("--budget-ms", type=int, default=10000, help="Chromium's virtual time budget")
    args = ap.parse_args()
    try:
        problems, summary = check(args)
    except Infra as e:
        print("check_report: cannot check %s: %s" % (args.report, e), file=sys.stderr)
        return 2
    if problems:
        print("check_report: %s: %d problem(s):" % (args.report, len(problems)))
        for p in problems:
            print("  " + p)
        return 1
    print("check_report: %s: OK (%s)" % (args.report, summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
