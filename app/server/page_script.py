"""What the page does that viser's JSON options cannot say: a few lines of JavaScript, sent once.

uPlot takes functions for two things the charts need, and viser passes its options as data only:
- the cursor legend of a log chart must show 10^value in its unit (2.1·10⁻⁴ rad), not the log₁₀
  value that the chart plots: series that carry `smcLog10` (the unit) and `smcFloor`/`smcCeil`
  (the axis's decades) get a `value` formatter that does so, and a linear chart's series with
  `smcUnit` one that writes three digits, a true minus sign and the unit (−97.2 N m); where the
  line's bucket spans a band, its ends follow ("4.83 (−150…80) N m");
- a band's two edges are series of their own, labelled "band": their legend entries are hidden
  (the legend names the lines), and a legend that wraps keeps each controller's entries on one line;
- a chart built in a hidden tab (the Phase plane) computes its axes at size 0 and shows no ticks
  until it is resized: a visible chart whose axes have no ticks is resized by a pixel (and back on
  the next look, if it needs one), which recomputes them (`redraw(false, true)` does not).

viser makes a slider's number box 3 rem wide, five characters: the page widens them (`BOX_REM`),
and one whose value still overflows grows to fit it.

Two things the script tells the server, each through a hidden text box of the page's own: a
drag-zoom on a time chart, as the chart and the range ("tau 6.78 6.80", `ZOOM_LABEL`, app/charts/zoom.py),
which the server answers that page alone with the range at every control step; and the dock tabs
the page shows ('["Live plots"]', `TABS_LABEL`, app/charts/shown_tabs.py), so that the server draws only
those.

A lesson step's card stands sticky at the top of its tab, and a new step scrolls the tab back to
its top.

It also carries what the server asks of every page that viser has no call for: `PageCommands`
writes a hidden element (`data-smc-tab`, with a sequence number), and the script opens that tab of
the plot panel once per number (a lesson step that shows the phase plane opens it).

viser's HTML element sets innerHTML, where a <script> does not run but an image's onerror does; the
script finds the charts in `window.__viserTestpoints.uplots`, where viser's client registers every
chart it draws (its own end-to-end hook). It runs once per page and only formats and redraws:
apart from the two boxes, nothing it does reaches the server.
"""

from __future__ import annotations

import html
import itertools
import json
import threading

import viser

_SCRIPT = r"""
(function () {
  if (window.__smcLabPage) return;
  window.__smcLabPage = true;
  var SUP = {"-": "⁻", "0": "⁰", "1": "¹", "2": "²", "3": "³", "4": "⁴", "5": "⁵", "6": "⁶",
             "7": "⁷", "8": "⁸", "9": "⁹"};
  function power(e) {
    if (e === 0) return "1";
    if (e === 1) return "10";
    return "10" + String(e).split("").map(function (c) { return SUP[c] || c; }).join("");
  }
  function decade(v, floor, ceil, digits) {  // 10^v as 6.2·10⁻³
    if (floor != null && v <= floor) return "≤ " + power(floor);
    if (ceil != null && v >= ceil) return "≥ " + power(ceil);
    var e = Math.floor(v), m = Math.pow(10, v - e);
    if (Number(m.toFixed(digits)) >= 10) { m = 1; e += 1; }
    return m.toFixed(digits) + "·" + power(e);
  }
  function linear(v) {  // three significant digits, a true minus sign: −97.2, 1.52·10⁵
    if (v === 0) return "0";
    var a = Math.abs(v), e = Math.floor(Math.log10(a)), text;
    if (e >= 5 || e <= -3) {
      var m = a / Math.pow(10, e);
      if (Number(m.toFixed(2)) >= 10) { m = 1; e += 1; }
      text = Number(m.toFixed(2)) + "·" + power(e);
    } else text = String(Number(a.toPrecision(3)));
    return (v < 0 ? "−" : "") + text;
  }
  // The band's ends at the cursor, beside the mean: the line's bucket's lowest and highest value
  // (series 2k+1 and 2k+2 hold line k's band, app/charts/styles.py); none where the band has no width,
  // nor where the chart's legend has no room for them in one row (`smcEnds`: it would wrap).
  function ends(u, si, idx) {
    if (idx == null || !u.data || !u.series[0].smcEnds) return null;  // (no room in its legend)
    var bands = u.series.filter(function (x) { return x.smcBand; }).length, k = si - 1 - bands;
    if (k < 0 || 2 * k + 2 > bands) return null;
    var hi = (u.data[2 * k + 1] || [])[idx], lo = (u.data[2 * k + 2] || [])[idx];
    if (hi == null || lo == null) return null;
    return hi - lo > 1e-6 * Math.max(Math.abs(hi), Math.abs(lo), 1e-12) ? [lo, hi] : null;
  }
  function formatter(s) {
    var log = s.smcLog10, unit = log || s.smcUnit, floor = s.smcFloor, ceil = s.smcCeil;
    return function (u, v, si, idx) {
      if (v == null || !isFinite(v)) return "–";
      var show = log ? function (x, d) { return decade(x, floor, ceil, d); } : linear;
      var text = show(v, 1), range = ends(u, si, idx);
      if (range) text += " (" + show(range[0], 0) + "…" + show(range[1], 0) + ")";
      return text + " " + unit;
    };
  }
  function look() {
    var charts = ((window.__viserTestpoints || {}).uplots) || {};
    Object.keys(charts).forEach(function (key) {
      try { fix(charts[key] && charts[key].chart); } catch (err) { /* a chart being torn down */ }
    });
  }
  function fix(u) {
      if (!u || !u.series || !u.root) return;
      // Every look, not once: a chart's series or legend rows may be made anew (uplot-react).
      var formatted = false;
      u.series.forEach(function (s) {
        if ((s.smcLog10 || s.smcUnit) && (!s.value || !s.value.smcLab)) {
          s.value = formatter(s);
          s.value.smcLab = true;
          formatted = true;
        }
      });
      // uPlot writes the legend's values when the cursor moves to another point: under a cursor
      // that has not moved since the chart was made, it would go on showing the exponents.
      if (formatted && u.cursor && u.cursor.idx != null && typeof u.setLegend === "function") {
        u.setLegend({idx: u.cursor.idx}, false);
      }
      u.root.querySelectorAll(".u-legend .u-series").forEach(function (row) {
        var label = row.querySelector(".u-label");
        if (label && label.textContent === "band" && row.style.display !== "none") row.style.display = "none";
      });
      keepGroups(u);
      // The cursor's crosshair goes when the pointer leaves the chart, on every chart it syncs
      // (not during a drag: a drag-zoom's start is the cursor's).
      if (u.over && !u.over.__smcLeave) {
        u.over.__smcLeave = true;
        u.over.addEventListener("mouseleave", function (ev) {
          if (ev.buttons) return;  // (a drag-zoom that runs past the edge goes on)
          var charts = ((window.__viserTestpoints || {}).uplots) || {};
          Object.keys(charts).forEach(function (key) {
            var c = charts[key] && charts[key].chart;
            if (c && typeof c.setCursor === "function") c.setCursor({left: -10, top: -10});
          });
        });
      }
      var shown = u.root.offsetWidth > 0 && u.root.offsetHeight > 0;
      var blank = u.axes.some(function (a) { return a.show !== false && !a._values; });
      if (shown && blank && (u.__smcResized || 0) < 40) {
        // A resize recomputes the axes (redraw(false, true) does not): a pixel narrower, then back.
        u.__smcResized = (u.__smcResized || 0) + 1;
        u.setSize({width: u.width + (u.__smcResized % 2 ? -1 : 1), height: u.height});
      }
  }
  // A legend that wraps keeps each controller's entries on one line: its first entry names the
  // controller ("STA τ₁", then "τ₂", "τ₃"), and a group that the line would split starts the next
  // one (a τ₃ at the start of a line read as the next controller's).
  function keepGroups(u) {
    var rows = Array.prototype.filter.call(u.root.querySelectorAll(".u-legend .u-series"),
                                           function (r) { return r.style.display !== "none"; });
    if (rows.length < 2 || !rows[0].offsetParent) return;
    // Laid out anew at every look: the breaks of a narrower moment (a chart drawn while its panel
    // opened) would stay otherwise.
    var breaks = u.root.querySelectorAll(".u-legend .smc-break");
    Array.prototype.forEach.call(breaks, function (b) { b.remove(); });
    var names = rows.map(function (r) {
      var label = r.querySelector(".u-label");
      return label ? label.textContent : "";
    });
    for (var i = 1; i < rows.length; i++) {
      if (names[i].indexOf(" ") <= 0) continue;  // not a group's first entry
      var j = i + 1;
      while (j < rows.length && names[j].indexOf(" ") <= 0) j++;
      if (rows[j - 1].offsetTop !== rows[i].offsetTop) {
        var br = document.createElement("tr");
        br.className = "smc-break";
        br.style.cssText = "display:block;width:100%;height:0;margin:0;padding:0;border:0";
        rows[i].parentNode.insertBefore(br, rows[i]);
      }
    }
  }
  var opened = {};
  function commands() {
    document.querySelectorAll("[data-smc-tab]").forEach(function (e) {
      var seq = e.getAttribute("data-smc-seq");
      if (opened[seq]) return;
      opened[seq] = true;
      var title = e.getAttribute("data-smc-tab");
      var tab = Array.prototype.find.call(document.querySelectorAll("[role=tab][data-dock-tab]"),
                                          function (t) { return t.title === title; });
      if (!tab) return;  // the dock's tab answers a key or a pointer press, not a bare click()
      tab.dispatchEvent(new KeyboardEvent("keydown", {key: "Enter", code: "Enter", bubbles: true}));
      if (tab.getAttribute("aria-selected") !== "true") {
        ["pointerdown", "mousedown", "pointerup", "mouseup", "click"].forEach(function (kind) {
          var Make = kind.indexOf("pointer") === 0 ? PointerEvent : MouseEvent;
          tab.dispatchEvent(new Make(kind, {bubbles: true, button: 0, isPrimary: true}));
        });
      }
    });
  }
  // A drag-zoom on a time chart: "key t0 t1" into the page's own hidden text box (app/charts/zoom.py),
  // which the server answers with that range at every control step; "" once it is zoomed out.
  var pressed = null, reported = "";
  document.addEventListener("pointerdown", function (ev) {
    var charts = ((window.__viserTestpoints || {}).uplots) || {};
    Object.keys(charts).forEach(function (key) {
      var u = charts[key] && charts[key].chart;
      if (u && u.root && u.root.contains(ev.target)) pressed = u;
    });
  }, true);
  function hiddenBox(text) {
    var label = Array.prototype.find.call(document.querySelectorAll("label"),
                                          function (l) { return l.textContent === text; });
    var row = label;
    while (row && !row.querySelector("input")) row = row.parentElement;
    if (row) row.style.display = "none";
    return row ? row.querySelector("input") : null;
  }
  function report(box, text) {
    var setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    setter.call(box, text);
    box.dispatchEvent(new Event("input", {bubbles: true}));
  }
  function zoom() {
    var box = hiddenBox(ZOOM_LABEL);
    if (!box) return;
    var found = null;
    var charts = ((window.__viserTestpoints || {}).uplots) || {};
    Object.keys(charts).forEach(function (key) {
      var u = charts[key] && charts[key].chart;
      if (!u || !u.series || !u.series[0] || !u.series[0].smcChart || u.series[0].smcDetail) return;
      var x = u.data && u.data[0];
      if (!x || x.length < 2 || !(u.root.offsetWidth > 0)) return;
      var span = x[x.length - 1] - x[0], min = u.scales.x.min, max = u.scales.x.max;
      if (min == null || max == null || max - min > 0.98 * span) return;
      if (!found || u === pressed) found = {key: u.series[0].smcChart, min: min, max: max};
    });
    var text = found ? found.key + " " + found.min.toFixed(6) + " " + found.max.toFixed(6) : "";
    if (text === reported) return;
    reported = text;
    report(box, text);
  }
  // The dock tabs this page shows, as a JSON list of titles, each time they change
  // (app/charts/shown_tabs.py): the server draws only the parts in a tab that a page shows. No
  // tab found: nothing is reported.
  var tabsReported = null;
  function tabs() {
    var all = document.querySelectorAll("[role=tab][data-dock-tab]");
    var box = all.length ? hiddenBox(TABS_LABEL) : null;
    if (!box) return;
    var shown = Array.prototype.filter.call(all, function (t) {
      return t.getAttribute("aria-selected") === "true";
    }).map(function (t) { return t.title; }).sort();
    var text = JSON.stringify(shown);
    if (text === tabsReported && box.value === text) return;
    tabsReported = text;
    report(box, text);
  }
  // A slider's number box is 3 rem wide in viser, which cuts "10.439" (the timeline past 10 s) and
  // the letter's α = 2√30 to "10.95": every box is a little wider, and one whose value still
  // overflows grows to fit it (and stays so: the slider beside it does not jump as values change).
  var style = document.createElement("style");
  var BOX = ".mantine-Slider-root + .mantine-NumberInput-root";
  // A menu's list is as wide as its longest entry, not as its box ("2. The boundary layer:
  // chattering agains" was cut at 1280 x 720); the box keeps its width in the panel.
  style.textContent = BOX + " { width: " + BOX_REM + "rem !important; }" +
    " .mantine-Select-dropdown { min-width: max-content !important; max-width: 90vw; }";
  document.head.appendChild(style);
  function boxes() {
    document.querySelectorAll(BOX).forEach(function (root) {
      var input = root.querySelector("input");
      if (!input || !input.clientWidth) return;
      var over = input.scrollWidth - input.clientWidth;
      if (over > 0) root.style.setProperty("width", (root.offsetWidth + over + 2) + "px", "important");
    });
  }
  // A lesson step's card ("Lesson 1 · step 3/4 · ...") stays at the top of its tab while the charts
  // below it scroll (a step that names its third chart is read with the card in view), and a new
  // step starts with its tab scrolled back to the top (the last step's scroll hid the next card).
  var CARD = /^Lesson .{1,120}? · step \d+\/\d+/;
  function cards() {
    document.querySelectorAll("p").forEach(function (p) {
      var head = CARD.exec(p.textContent);
      if (!head || !p.getClientRects().length) return;
      var row = p;  // the card's own row in the tab: its first ancestor with siblings
      while (row.parentElement && row.parentElement.children.length === 1) row = row.parentElement;
      if (!row.parentElement || row.__smcCard === head[0]) return;
      row.__smcCard = head[0];
      row.style.position = "sticky";
      row.style.top = "0";
      row.style.zIndex = "3";
      row.style.background = "var(--mantine-color-body, #fff)";
      row.style.boxShadow = "0 2px 4px rgba(0, 0, 0, 0.12)";
      var box = row.parentElement;
      while (box && !(box.scrollHeight > box.clientHeight &&
                      /(auto|scroll)/.test(getComputedStyle(box).overflowY))) box = box.parentElement;
      if (box) box.scrollTop = 0;
    });
  }
  look();
  boxes();
  setInterval(function () { look(); commands(); zoom(); tabs(); boxes(); cards(); }, 250);
})();
"""


ZOOM_LABEL = "smc-zoom"
"""The label of each page's hidden text box that carries its drag-zoom to the server."""
TABS_LABEL = "smc-tabs"
"""The label of each page's hidden text box that tells the server which tabs the page shows."""
BOX_REM = 3.75
"""Width of a slider's number box [rem] (viser's 3 holds five characters; this, seven: "100.000")."""


def page_script_html() -> str:
    """An HTML fragment that runs the page script once (an image that fails to load, invisibly)."""
    labels = [
        f"var ZOOM_LABEL = {json.dumps(ZOOM_LABEL)};",
        f"var TABS_LABEL = {json.dumps(TABS_LABEL)};",
        f"var BOX_REM = {BOX_REM};",
    ]
    lines = [*labels, *(x.strip() for x in _SCRIPT.splitlines())]
    code = "\n".join(lines)  # one statement a line: a // comment ends at its line
    return f'<img alt="" src="data:," style="display:none" onerror="{html.escape(code, quote=True)}">'


class PageCommands:
    """What the server asks every page to do that viser has no call for (read by the page script)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._html = gui.add_html("")
        self._seq = itertools.count(1)
        self._lock = threading.Lock()

    def open_tab(self, title: str) -> None:
        """Open the plot panel's tab of this title on every page (once; a page may then leave it)."""
        with self._lock:
            seq = next(self._seq)
            self._html.content = (
                f'<span hidden data-smc-tab="{html.escape(title, quote=True)}" data-smc-seq="{seq}"></span>'
            )
