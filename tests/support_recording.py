"""Readers of a Rerun recording's text logs, documents, images, series styles and blueprint,
for the tests of the recordings only: production code never reads them back (the public
reader is validate.present.recording.read_scalar_series)."""

from __future__ import annotations

import os

import rerun as rr


def read_text_logs(path: str | os.PathLike) -> dict[str, list[tuple[float, str]]]:
    """Every text log line in a recording: entity path -> [(time [s], text)], sorted by time."""
    logs: dict[str, list[tuple[float, str]]] = {}
    for chunk in rr.chunk.RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        if "TextLog:text" not in batch.schema.names or "time" not in batch.schema.names:
            continue
        t_ns = batch.column("time").cast("int64").to_numpy()
        texts = [v[0] for v in batch.column("TextLog:text").to_pylist()]
        logs.setdefault(chunk.entity_path, []).extend(zip(t_ns * 1e-9, texts, strict=True))
    return {entity: sorted(lines) for entity, lines in logs.items()}


def read_text_documents(path: str | os.PathLike) -> dict[str, str]:
    """Every text document in a recording: entity path -> its text."""
    docs = {}
    for chunk in rr.chunk.RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        if "TextDocument:text" in batch.schema.names:
            docs[chunk.entity_path] = batch.column("TextDocument:text").to_pylist()[0][0]
    return docs


def read_image_entities(path: str | os.PathLike) -> set[str]:
    """The entity paths that hold an image (for tests)."""
    return {chunk.entity_path for chunk in rr.chunk.RrdReader(str(path)).store().stream()
            if "EncodedImage:blob" in chunk.to_record_batch().schema.names}


def _rgba(packed: int) -> tuple[int, int, int, int]:
    return tuple(int(packed) >> s & 0xFF for s in (24, 16, 8, 0))


def read_series_styles(path: str | os.PathLike) -> dict[str, dict]:
    """Every series style logged in a recording: entity path -> {"color" (r, g, b, a),
    "width", "name"} (for tests)."""
    out = {}
    for chunk in rr.chunk.RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        if "SeriesLines:colors" in batch.schema.names:
            out[chunk.entity_path] = {
                "color": _rgba(batch.column("SeriesLines:colors").to_pylist()[0][0]),
                "width": batch.column("SeriesLines:widths").to_pylist()[0][0],
                "name": batch.column("SeriesLines:names").to_pylist()[0][0]}
    return out


def read_blueprint(path: str | os.PathLike) -> dict[str, dict]:
    """A recording's default blueprint, for tests: "view/<id>" -> {"name", "kind", "origin",
    "contents", "range", "legend", "overrides" {entity: {"color", "width", "name"}}} and
    "container/<id>" -> {"name", "contents" (ids in order)}."""
    reader = rr.chunk.RrdReader(str(path))
    items: dict[str, dict] = {}
    for chunk in reader.store(store=reader.blueprints()[0]).stream():
        batch = chunk.to_record_batch()
        parts = chunk.entity_path.strip("/").split("/")
        if parts[0] not in ("view", "container") or len(parts) < 2:
            continue
        item = items.setdefault("/".join(parts[:2]), {"overrides": {}})
        col = {n: batch.column(n).to_pylist()[0] for n in batch.schema.names if ":" in n}
        if len(parts) == 2:
            for key, field in (("name", "display_name"), ("kind", "class_identifier"),
                               ("origin", "space_origin"), ("contents", "contents")):
                for prefix in ("ViewBlueprint:", "ContainerBlueprint:"):
                    if prefix + field in col:
                        value = col[prefix + field]
                        item[key] = value if key == "contents" else value[0]
        elif parts[2] == "ViewContents" and len(parts) == 3:
            item["contents"] = col["ViewContents:query"]
        elif parts[2] == "ScalarAxis":
            item["range"] = tuple(col["ScalarAxis:range"][0])
        elif parts[2] == "PlotLegend":
            item["legend"] = bool(col.get("PlotLegend:visible", [True])[0])
        elif parts[2] == "ViewContents" and "SeriesLines:colors" in col:
            entity = "/" + "/".join(parts[4:parts.index("visualizers")])
            item["overrides"][entity] = {"color": _rgba(col["SeriesLines:colors"][0]),
                                         "width": col["SeriesLines:widths"][0],
                                         "name": col["SeriesLines:names"][0]}
    return items
