"""Widgets without a kernel: every widget view of an executed lesson becomes what it showed.

nbclient keeps the widgets' last state in ``nb.metadata.widgets``; from it, the
output of an ``interact`` becomes its figure, an ipympl canvas its last image, a
slider a line with its label and value.  An output that also carries a site
bundle (a published strip or scene, :mod:`.strips`) keeps that bundle instead:
the builder turns it into a picture the reader scrubs.
"""
from __future__ import annotations

import copy
import html

__all__ = ["WIDGET_VIEW", "WIDGET_STATE", "STRIP_MIME", "SCENE_MIME", "staticise_widgets"]

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
STRIP_MIME = "application/vnd.animlib.strip+json"
SCENE_MIME = "application/vnd.animlib.scene+json"


def _widget_outputs(model_id: str, state: dict, seen: set) -> list[dict]:
    """Static outputs standing in for the widget ``model_id`` (recursively)."""
    import nbformat

    entry = state.get(model_id)
    if entry is None or model_id in seen:
        return []
    seen = seen | {model_id}
    name = entry.get("model_name", "")
    st = entry.get("state", {})
    out: list[dict] = []

    def children(key="children"):
        refs = st.get(key) or []
        if isinstance(refs, str):
            refs = [refs]
        res = []
        for ref in refs:
            if isinstance(ref, str) and ref.startswith("IPY_MODEL_"):
                res += _widget_outputs(ref[len("IPY_MODEL_"):], state, seen)
        return res

    if name == "OutputModel":
        for o in st.get("outputs", []):
            out += _static_outputs([nbformat.from_dict(o)], state, seen)
    elif name == "MPLCanvasModel":  # ipympl keeps its last image while no front end is attached
        url = st.get("_data_url") or ""
        b64 = url.split(",", 1)[1] if url.startswith("data:") else url
        if b64:
            out.append(nbformat.v4.new_output("display_data", data={"image/png": b64}))
    elif name == "ImageModel":
        for buf in entry.get("buffers", []):
            if buf.get("path") == ["value"] and buf.get("encoding", "base64") == "base64":
                fmt = st.get("format", "png")
                out.append(nbformat.v4.new_output(
                    "display_data", data={f"image/{fmt}": buf.get("data", "")}))
    elif name in ("HTMLModel", "HTMLMathModel"):
        out.append(nbformat.v4.new_output("display_data", data={"text/html": st.get("value", "")}))
    elif name == "LabelModel":
        out.append(nbformat.v4.new_output("display_data", data={"text/plain": st.get("value", "")}))
    elif "children" in st:  # boxes, interact's VBox
        out += children()
    elif "value" in st and name.endswith("Model"):  # sliders, dropdowns, checkboxes, text
        value = st["value"]
        if isinstance(value, (list, tuple)):
            value = " – ".join(str(v) for v in value)
        label = html.escape(str(st.get("description") or ""))
        kind = html.escape(name[: -len("Model")])
        out.append(nbformat.v4.new_output("display_data", data={
            "text/html": (
                f'<div class="animlib-static-widget" style="color:#555;font-size:90%">'
                f"{label} <b>{html.escape(str(value))}</b> "
                f'<span style="color:#999">({kind}; drag it when the lesson runs in '
                f"JupyterLab)</span></div>"),
            "text/plain": f"{st.get('description') or ''} {value}"}))
    return out


def _static_outputs(outputs, state: dict, seen: set = frozenset()) -> list:
    res = []
    for o in outputs:
        rich = o.get("output_type") in ("display_data", "execute_result")
        data = o.get("data", {}) if rich else {}
        if WIDGET_VIEW in data and (STRIP_MIME in data or SCENE_MIME in data):
            o = copy.deepcopy(o)         # the published bundle stands in for the widget
            o["data"] = {k: v for k, v in o["data"].items() if k != WIDGET_VIEW}
            res.append(o)
        elif WIDGET_VIEW in data:
            static = _widget_outputs(data[WIDGET_VIEW].get("model_id", ""), state, set(seen))
            rich = {k: v for k, v in data.items() if k not in (WIDGET_VIEW, "text/plain")}
            if not static and rich:  # no usable widget state: keep the output's own picture
                o = copy.deepcopy(o)
                o["data"] = {k: v for k, v in o["data"].items() if k != WIDGET_VIEW}
                static = [o]
            res += static
        else:
            res.append(o)
    return res


def staticise_widgets(nb) -> None:
    """Replace every widget view in ``nb`` by static outputs and drop the widget state.

    Works on the state that nbclient stores in ``nb.metadata.widgets`` after
    execution (in place).
    """
    state = nb.metadata.get("widgets", {}).get(WIDGET_STATE, {}).get("state", {})
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = _static_outputs(cell.outputs, state)
    nb.metadata.pop("widgets", None)
