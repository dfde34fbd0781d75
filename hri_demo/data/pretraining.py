"""Readers for the pre-training datasets' on-disk formats: Flickr8K captions and COCO instances.

The paper pre-trains its language side on Flickr8K and its detector on MS-COCO. Neither can be
downloaded here, so these readers turn a local copy into the same
:class:`~hri_demo.vocab.records.Sample` records the simulator reader yields, and the same training
command can use either.

Both readers check the whole annotation file when called, before anything is yielded, and raise
:class:`DatasetFormatError` on the first problem. Images are then loaded one at a time as the
samples are consumed (a missing or unreadable image is reported when its turn comes). Images are
(H, W, 3) uint8 RGB, read with OpenCV as stored: EXIF orientation is ignored, as COCO's widths,
heights and boxes are measured on the stored pixels.

Coordinates: pixels, x to the right and y down, origin at the top-left corner of the image. COCO's
``bbox`` is ``[x, y, width, height]`` (top-left corner, then size); a
:class:`~hri_demo.vocab.records.Box` has ``x0, y0`` inclusive and ``x1, y1`` exclusive, so
``x0, y0, x1, y1 = x, y, x + width, y + height``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from itertools import islice
from pathlib import Path

import cv2
import numpy as np

from hri_demo.vocab.records import Box, Sample

#: Captions per image in Flickr8K, numbered ``#0`` .. ``#4``.
FLICKR8K_CAPTIONS = 5


class DatasetFormatError(ValueError):
    """A dataset file that does not follow its format: ``FILE: WHERE: WHAT``, on one line.

    ``where`` is ``"line N"`` for text files and a JSON location (``"annotations[3].bbox"``,
    ``"top level"``) for JSON files.
    """

    def __init__(self, file: Path | str, where: str, what: str):
        self.file, self.where, self.what = Path(file), where, what
        super().__init__(f"{file}: {where}: {what}".replace("\r", "\\r").replace("\n", "\\n"))

    def __reduce__(self):
        return type(self), (self.file, self.where, self.what)


def _check_limit(limit: int | None) -> None:
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 0):
        raise ValueError(f"limit must be None or an integer >= 0, got {limit!r}")


def _load_rgb(path: Path, file: Path, where: str) -> np.ndarray | None:
    """The image at ``path`` as (H, W, 3) uint8 RGB; ``None`` if there is no such file."""
    if not path.is_file():
        return None
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    if bgr is None:
        raise DatasetFormatError(file, where, f"image file {str(path)!r} is unreadable")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


# --- Flickr8K ---------------------------------------------------------------------------------

#: Per image (first-seen order): caption number -> (line number, caption).
_Captions = dict[str, dict[int, tuple[int, str]]]


def read_flickr8k(
    captions_file: Path,
    images_dir: Path,
    *,
    limit: int | None = None,
    skip_missing_images: bool = False,
) -> Iterator[Sample]:
    """Samples from Flickr8K's ``Flickr8k.token.txt``: one per image, with its five captions.

    Each non-blank line is ``IMAGE_NAME#i<TAB>caption`` with ``i`` in 0..4; an image's lines
    need not be adjacent. Samples come in the order images are first named, ``references`` are
    the captions ordered by ``i`` (stripped of surrounding white space, otherwise as written),
    ``source`` is ``"flickr8k:IMAGE_NAME"``; there are no boxes, intent or suggestion. The image
    is ``images_dir / IMAGE_NAME``. ``limit``: at most this many samples.

    The original caption file names one image, ``2258277193_586949ec62.jpg.1``, that the image
    folder lacks: pass ``skip_missing_images=True`` to leave such images out instead of raising.
    An image file that exists but cannot be decoded is always an error.
    """
    _check_limit(limit)
    captions_file, images_dir = Path(captions_file), Path(images_dir)
    captions = _parse_flickr8k(captions_file)
    samples = _flickr8k_samples(captions_file, images_dir, captions, skip_missing_images)
    return islice(samples, limit)


def _parse_flickr8k(file: Path) -> _Captions:
    """All captions of the file, checked line by line, then five per image."""
    captions: _Captions = {}
    for number, raw in enumerate(file.read_bytes().splitlines(), start=1):
        try:
            line = raw.decode("utf-8-sig" if number == 1 else "utf-8")
        except UnicodeDecodeError as e:
            raise DatasetFormatError(file, f"line {number}", f"not UTF-8 text ({e.reason})") from e
        if line.strip():
            image, i, caption = _parse_flickr8k_line(file, number, line)
            seen = captions.setdefault(image, {})
            if i in seen:
                what = f"duplicate caption #{i} for {image!r} (first on line {seen[i][0]})"
                raise DatasetFormatError(file, f"line {number}", what)
            seen[i] = (number, caption)
    for image, seen in captions.items():
        if len(seen) != FLICKR8K_CAPTIONS:
            first = min(n for n, _ in seen.values())
            what = f"image {image!r} has {len(seen)} captions, expected {FLICKR8K_CAPTIONS}"
            raise DatasetFormatError(file, f"line {first}", what)
    return captions


def _parse_flickr8k_line(file: Path, number: int, line: str) -> tuple[str, int, str]:
    """``(image name, caption number, caption)`` of one non-blank line."""
    where = f"line {number}"
    name, tab, caption = line.partition("\t")
    if not tab:
        raise DatasetFormatError(file, where, "no tab between 'IMAGE_NAME#i' and the caption")
    image, hash_, index = name.strip().rpartition("#")
    if not hash_ or not image:
        raise DatasetFormatError(file, where, f"expected 'IMAGE_NAME#i', got {name.strip()!r}")
    if index not in {str(i) for i in range(FLICKR8K_CAPTIONS)}:
        what = f"caption number must be 0..{FLICKR8K_CAPTIONS - 1}, got {index!r}"
        raise DatasetFormatError(file, where, what)
    if not caption.strip():
        raise DatasetFormatError(file, where, f"empty caption for {image!r}")
    return image, int(index), caption.strip()


def _flickr8k_samples(
    file: Path, images_dir: Path, captions: _Captions, skip_missing: bool
) -> Iterator[Sample]:
    for image_name, seen in captions.items():
        path = images_dir / image_name
        where = f"line {min(n for n, _ in seen.values())}"
        image = _load_rgb(path, file, where)
        if image is None:
            if skip_missing:
                continue
            raise DatasetFormatError(file, where, f"image file {str(path)!r} is missing")
        references = tuple(seen[i][1] for i in range(FLICKR8K_CAPTIONS))
        yield Sample(image=image, references=references, source=f"flickr8k:{image_name}")


# --- COCO instances ---------------------------------------------------------------------------

_KINDS = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v),
}


def _json_type(value: object) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # json reads NaN and Infinity
    names = {bool: "boolean", int: "integer", float: "number", str: "string", type(None): "null"}
    return names.get(type(value)) or ("object" if isinstance(value, dict) else "array")


def _field(file: Path, obj: dict, where: str, key: str, kind: str) -> object:
    """``obj[key]``, which must exist and be of JSON ``kind``."""
    if key not in obj:
        raise DatasetFormatError(file, where, f"missing field {key!r}")
    value = obj[key]
    if not _KINDS[kind](value):
        raise DatasetFormatError(
            file, f"{where}.{key}", f"expected {kind}, got {_json_type(value)}"
        )
    return value


def _records(file: Path, doc: object, key: str) -> list[tuple[str, dict]]:
    """``(location, record)`` for each object of the top-level array ``key``."""
    if not isinstance(doc, dict):
        raise DatasetFormatError(file, "top level", f"expected object, got {_json_type(doc)}")
    if key not in doc:
        raise DatasetFormatError(file, "top level", f"missing key {key!r}")
    if not isinstance(doc[key], list):
        raise DatasetFormatError(file, key, f"expected array, got {_json_type(doc[key])}")
    records = [(f"{key}[{k}]", record) for k, record in enumerate(doc[key])]
    for where, record in records:
        if not isinstance(record, dict):
            raise DatasetFormatError(file, where, f"expected object, got {_json_type(record)}")
    return records


def read_coco_instances(
    annotations_file: Path,
    images_dir: Path,
    *,
    limit: int | None = None,
    categories: set[str] | None = None,
    skip_empty_boxes: bool = False,
) -> Iterator[Sample]:
    """Samples from a COCO ``instances_*.json``: one per image, with its object boxes.

    Reads the top-level arrays ``images`` (``id``, ``file_name``, ``width``, ``height``; pixels),
    ``categories`` (``id``, ``name``) and ``annotations`` (``id``, ``image_id``, ``category_id``,
    ``bbox`` = ``[x, y, width, height]`` in pixels from the top-left corner, ``iscrowd`` 0 or 1);
    other fields are ignored. Samples come in ``images`` order, each with ``boxes`` = one
    ``Box(category name, x, y, x + width, y + height)`` per non-crowd annotation, in annotation
    order; ``source`` is ``"coco:FILE_NAME"`` and ``meta["image_id"]`` the COCO image id. The
    image is ``images_dir / FILE_NAME`` and must be ``width`` x ``height`` pixels.

    ``categories``: keep only boxes of these category names (every image is still yielded); a
    name the file does not have is a ``ValueError``. ``limit``: at most this many samples.

    A box with a negative corner or a width or height <= 0 is an error. The original
    ``instances_train2017.json`` has two boxes of height 0 (one is annotation 918, on image
    200365): pass ``skip_empty_boxes=True`` to drop boxes of width or height exactly 0 instead.
    """
    _check_limit(limit)
    file, images_dir = Path(annotations_file), Path(images_dir)
    doc = _load_json(file)
    names = _coco_categories(file, doc)
    if categories is not None and (unknown := set(categories) - set(names.values())):
        raise ValueError(f"{file}: no such categories: {sorted(unknown)}")
    images = _coco_images(file, doc)
    boxes = _coco_boxes(file, doc, images, names, skip_empty_boxes)
    if categories is not None:
        boxes = {i: [b for b in bs if b.cls in categories] for i, bs in boxes.items()}
    return islice(_coco_samples(file, images_dir, images, boxes), limit)


def _load_json(file: Path) -> object:
    try:
        return json.loads(file.read_bytes())
    except json.JSONDecodeError as e:
        where = f"line {e.lineno} col {e.colno}"
        raise DatasetFormatError(file, where, f"invalid JSON: {e.msg}") from e
    except UnicodeDecodeError as e:
        raise DatasetFormatError(file, f"byte {e.start}", f"not UTF-8 text ({e.reason})") from e


def _coco_categories(file: Path, doc: object) -> dict[int, str]:
    """Category id -> name."""
    names: dict[int, str] = {}
    for where, record in _records(file, doc, "categories"):
        cid = _field(file, record, where, "id", "integer")
        name = _field(file, record, where, "name", "string")
        if not name.strip():
            raise DatasetFormatError(file, f"{where}.name", "empty category name")
        if cid in names:
            raise DatasetFormatError(file, f"{where}.id", f"duplicate category id {cid}")
        names[cid] = name
    return names


def _coco_images(file: Path, doc: object) -> dict[int, tuple[str, str, int, int]]:
    """Image id -> (location, file name, width, height), in ``images`` order."""
    images: dict[int, tuple[str, str, int, int]] = {}
    for where, record in _records(file, doc, "images"):
        iid = _field(file, record, where, "id", "integer")
        name = _field(file, record, where, "file_name", "string")
        width = _field(file, record, where, "width", "integer")
        height = _field(file, record, where, "height", "integer")
        if not name.strip():
            raise DatasetFormatError(file, f"{where}.file_name", "empty file name")
        for key, size in (("width", width), ("height", height)):
            if size <= 0:
                raise DatasetFormatError(file, f"{where}.{key}", f"must be > 0, got {size}")
        if iid in images:
            what = f"duplicate image id {iid} (also {images[iid][0]})"
            raise DatasetFormatError(file, f"{where}.id", what)
        images[iid] = (where, name, width, height)
    return images


def _coco_boxes(
    file: Path, doc: object, images: dict, names: dict[int, str], skip_empty: bool
) -> dict[int, list[Box]]:
    """Image id -> its non-crowd boxes; every annotation is checked, crowd ones too."""
    boxes: dict[int, list[Box]] = {iid: [] for iid in images}
    for where, record in _records(file, doc, "annotations"):
        _field(file, record, where, "id", "integer")
        iid = _field(file, record, where, "image_id", "integer")
        cid = _field(file, record, where, "category_id", "integer")
        crowd = _field(file, record, where, "iscrowd", "integer")
        bbox = _bbox(file, record, where, allow_empty=skip_empty)
        if iid not in images:
            raise DatasetFormatError(file, f"{where}.image_id", f"no image with id {iid}")
        if cid not in names:
            raise DatasetFormatError(file, f"{where}.category_id", f"no category with id {cid}")
        if crowd not in (0, 1):
            raise DatasetFormatError(file, f"{where}.iscrowd", f"must be 0 or 1, got {crowd}")
        x, y, w, h = bbox
        if not crowd and w > 0 and h > 0:
            boxes[iid].append(Box(cls=names[cid], x0=x, y0=y, x1=x + w, y1=y + h))
    return boxes


def _bbox(
    file: Path, record: dict, where: str, *, allow_empty: bool
) -> tuple[float, float, float, float]:
    """``[x, y, width, height]`` as floats, checked: corner >= 0, size > 0 (or 0 if allowed)."""
    bbox = _field(file, record, where, "bbox", "array")
    where = f"{where}.bbox"
    if len(bbox) != 4 or not all(_KINDS["number"](v) for v in bbox):
        raise DatasetFormatError(file, where, f"expected [x, y, width, height] numbers, got {bbox}")
    x, y, w, h = (float(v) for v in bbox)
    if x < 0 or y < 0:
        raise DatasetFormatError(file, where, f"negative corner in {bbox}")
    if w < 0 or h < 0 or (not allow_empty and min(w, h) == 0):
        raise DatasetFormatError(file, where, f"width and height must be > 0, got {bbox}")
    return x, y, w, h


def _coco_samples(
    file: Path, images_dir: Path, images: dict, boxes: dict[int, list[Box]]
) -> Iterator[Sample]:
    for iid, (where, name, width, height) in images.items():
        path = images_dir / name
        image = _load_rgb(path, file, where)
        if image is None:
            raise DatasetFormatError(file, where, f"image file {str(path)!r} is missing")
        if image.shape[:2] != (height, width):
            size = f"{image.shape[1]}x{image.shape[0]}"
            what = f"image file {str(path)!r} is {size} pixels, file says {width}x{height}"
            raise DatasetFormatError(file, where, what)
        source = f"coco:{name}"
        yield Sample(image=image, boxes=tuple(boxes[iid]), source=source, meta={"image_id": iid})
