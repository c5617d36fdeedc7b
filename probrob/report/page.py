"""One self-contained HTML page: the table, the run's settings and the plotly figures.

The page needs no server and no network. plotly.js (the copy that ships inside the
``plotly`` Python package, about 4.8 MB) and the figures' JSON are stored gzip-compressed
and base64-encoded in the page and unpacked by the browser's own ``DecompressionStream``,
which keeps a report of the default runs near 2 MB instead of over 5 MB.
"""

from __future__ import annotations

import base64
import functools
import gzip
import html
import json
import math
from typing import Any, Sequence

import numpy as np


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy arrays and scalars as lists and numbers, NaN and infinities as None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return float(f"{f:.6g}") if math.isfinite(f) else None     # six digits, as the traces
    return obj


def _packed(text: str) -> str:
    return base64.b64encode(gzip.compress(text.encode("utf-8"), 9, mtime=0)).decode("ascii")


@functools.cache
def packed_plotlyjs() -> str:
    """plotly.js of the installed ``plotly`` package, gzip + base64 (computed once)."""
    from plotly.offline import get_plotlyjs

    return _packed(get_plotlyjs())


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    return f"{float(v):.4g}"


def metrics_table_html(doc: dict) -> str:
    """The estimators (rows) by metrics (columns) as a sortable HTML table: ``mean ± std``;
    a header click sorts by the means (again: the other way)."""
    estimators = doc.get("estimators") or {}
    metrics: dict[str, None] = {}
    for entry in estimators.values():
        metrics.update(dict.fromkeys(entry.get("metrics", {})))
    head = "".join(f"<th data-col='{i + 1}'>{html.escape(m)}</th>" for i, m in enumerate(metrics))
    timing = any("timing" in e for e in estimators.values())
    head = f"<th data-col='0'>estimator</th>{head}" + (
        f"<th data-col='{len(metrics) + 1}'>step ms (median)</th>" if timing else "")
    rows = []
    for name, entry in estimators.items():
        cells = [f"<td data-value='{html.escape(name)}'>{html.escape(name)}</td>"]
        for m in metrics:
            s = entry.get("metrics", {}).get(m) or {}
            mean = s.get("mean")
            cells.append(f"<td data-value='{'' if mean is None else mean}'>{_fmt(mean)} ± {_fmt(s.get('std'))}</td>")
        if timing:
            t = (entry.get("timing") or {}).get("step_ms_median")
            cells.append(f"<td data-value='{'' if t is None else t}'>{_fmt(t)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (f"<table class='sortable' id='metrics'><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table>")


#: Settings shown in the page, in this order, when the document has them.
SETTING_KEYS = ("scenario", "world", "seed", "runs", "n_steps", "profile", "fast", "options",
                "run_seeds", "scene_seeds", "fault_sets", "episodes_per_fault_set", "tolerance_mm")


def settings_html(doc: dict) -> str:
    """The run's settings, the package versions and the seeds as a two-column table."""
    rows = []
    for key in SETTING_KEYS:
        if key in doc:
            value = doc[key]
            text = value if isinstance(value, str) else json.dumps(value)
            rows.append(f"<tr><th>{key}</th><td>{html.escape(str(text))}</td></tr>")
    versions = ", ".join(f"{k} {v}" for k, v in (doc.get("versions") or {}).items())
    rows.append(f"<tr><th>versions</th><td>{html.escape(versions)}</td></tr>")
    info = doc.get("scenario_info")
    if isinstance(info, dict):
        short = {k: v for k, v in info.items() if not isinstance(v, (dict, list)) or len(json.dumps(v)) < 200}
        rows.append(f"<tr><th>scenario_info</th><td><code>{html.escape(json.dumps(short))}</code></td></tr>")
    return f"<table class='settings'>{''.join(rows)}</table>"


_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.85em}
th,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:right}
table.settings th,table.settings td{text-align:left}
table.sortable th{cursor:pointer;background:#f2f2f2}
table.sortable th.asc::after{content:" \\25B2"} table.sortable th.desc::after{content:" \\25BC"}
.pr-fig{min-height:420px;margin-bottom:2em}
#status{color:#a00}
.scroll{overflow-x:auto}
"""

_JS = """
(function(){
function unpack(b64){
  const bytes=Uint8Array.from(atob(b64),c=>c.charCodeAt(0));
  const ds=new DecompressionStream('gzip');
  return new Response(new Blob([bytes]).stream().pipeThrough(ds)).text();
}
function sortable(t){
  t.querySelectorAll('th').forEach(function(th){
    th.addEventListener('click',function(){
      const col=+th.dataset.col, asc=!th.classList.contains('asc');
      t.querySelectorAll('th').forEach(h=>h.classList.remove('asc','desc'));
      th.classList.add(asc?'asc':'desc');
      const body=t.tBodies[0], rows=Array.from(body.rows);
      rows.sort(function(a,b){
        const x=a.cells[col].dataset.value, y=b.cells[col].dataset.value;
        const nx=parseFloat(x), ny=parseFloat(y);
        const c=(isNaN(nx)||isNaN(ny))?String(x).localeCompare(String(y)):nx-ny;
        return asc?c:-c;});
      rows.forEach(r=>body.appendChild(r));
    });
  });
}
document.querySelectorAll('table.sortable').forEach(sortable);
async function main(){
  const js=await unpack(document.getElementById('plotlyjs').textContent.trim());
  const s=document.createElement('script'); s.textContent=js; document.head.appendChild(s);
  const figs=JSON.parse(await unpack(document.getElementById('figures').textContent.trim()));
  for(const f of figs){
    const el=document.getElementById(f.id);
    await Plotly.newPlot(el,f.data,f.layout,{responsive:true,displaylogo:false});
    if(f.frames&&f.frames.length){await Plotly.addFrames(el,f.frames);}
  }
  window.probrobReady=true;
}
main().catch(function(e){document.getElementById('status').textContent='the figures failed: '+e;
  console.error(e); window.probrobReady='failed';});
})();
"""


def render_page(doc: dict, sections: Sequence[tuple[str, Sequence[tuple[str, dict]]]],
                *, title: str | None = None) -> str:
    """The page's HTML: a header, the table, the settings, then ``sections`` of figures
    (``(heading, [(title, plotly figure dict), ...])``)."""
    from probrob.experiments.tables import summary_line

    title = title or f"probrob {doc.get('scenario')}: results"
    figures, body = [], []
    for heading, figs in sections:
        if not figs:
            continue
        body.append(f"<h2>{html.escape(heading)}</h2>")
        for fig_title, fig in figs:
            fid = f"fig{len(figures)}"
            body.append(f"<h3>{html.escape(fig_title)}</h3><div class='pr-fig' id='{fid}'></div>")
            figures.append({"id": fid, **jsonable(fig)})
    data = _packed(json.dumps(figures, separators=(",", ":"), allow_nan=False))
    return (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
            f"<h1>{html.escape(title)}</h1><p>{html.escape(summary_line(doc))}</p>"
            f"<p id='status'></p>"
            f"<h2>Results (click a column to sort)</h2><div class='scroll'>{metrics_table_html(doc)}</div>"
            f"<h2>Settings, versions and seeds</h2>{settings_html(doc)}"
            + "".join(body)
            + f"<script type='application/octet-stream' id='plotlyjs'>{packed_plotlyjs()}</script>"
            f"<script type='application/octet-stream' id='figures'>{data}</script>"
            f"<script>{_JS}</script></body></html>\n")
