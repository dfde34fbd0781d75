"""Pre-training readers: Flickr8K captions and COCO instances, on tiny files written here."""

import copy
import json

import cv2
import numpy as np
import pytest

from hri_demo.data.pretraining import DatasetFormatError, read_coco_instances, read_flickr8k
from hri_demo.vocab.records import Box


def _write_image(path, height, width, seed):
    """Write a random RGB image as a (lossless) PNG; return the RGB array."""
    rgb = np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return rgb


def _assert_error(excinfo, file, where):
    """The error names the file and the location, on one line."""
    err = excinfo.value
    assert isinstance(err, ValueError)
    assert (err.file, err.where) == (file, where)
    message = str(err)
    assert message.startswith(f"{file}: {where}: ")
    assert "\n" not in message


# --- Flickr8K ---------------------------------------------------------------------------------

# Two images, lines of "b.png" not adjacent and not in caption order, blank lines in between.
CAPTIONS = [
    "a.png#0\tA person makes tea .",
    "b.png#3\tb three",
    "a.png#1\tSomeone boils water .",
    "",
    "a.png#2\ta two",
    "a.png#3\ta three",
    "b.png#0\tb zero",
    "a.png#4\ta four",
    "   ",
    "b.png#1\tb one",
    "b.png#4\tb four",
    "b.png#2\t  b two  ",
]


@pytest.fixture
def flickr(tmp_path):
    images = tmp_path / "Flicker8k_Dataset"
    images.mkdir()
    written = {"a.png": _write_image(images / "a.png", 6, 8, 0)}
    written["b.png"] = _write_image(images / "b.png", 5, 4, 1)
    captions = tmp_path / "Flickr8k.token.txt"
    captions.write_text("\n".join(CAPTIONS) + "\n")
    return captions, images, written


def test_flickr8k_round_trip(flickr):
    captions, images, written = flickr
    samples = list(read_flickr8k(captions, images))
    assert [s.source for s in samples] == ["flickr8k:a.png", "flickr8k:b.png"]
    assert samples[0].references == (
        "A person makes tea .",
        "Someone boils water .",
        "a two",
        "a three",
        "a four",
    )
    assert samples[1].references == ("b zero", "b one", "b two", "b three", "b four")
    for sample in samples:
        image = written[sample.source.removeprefix("flickr8k:")]
        assert sample.image.dtype == np.uint8
        np.testing.assert_array_equal(sample.image, image)
        assert sample.boxes == ()
        assert sample.intent is None and sample.suggestion is None


def test_flickr8k_crlf_and_bom(flickr):
    captions, images, _ = flickr
    captions.write_bytes(b"\xef\xbb\xbf" + "\r\n".join(CAPTIONS).encode())
    assert len(list(read_flickr8k(captions, images))) == 2


def test_flickr8k_limit(flickr):
    captions, images, _ = flickr
    assert [s.source for s in read_flickr8k(captions, images, limit=1)] == ["flickr8k:a.png"]
    assert list(read_flickr8k(captions, images, limit=0)) == []
    with pytest.raises(ValueError, match="limit"):
        read_flickr8k(captions, images, limit=-1)


def _with(line_number, line):
    """CAPTIONS with 1-based line ``line_number`` replaced (or added at the end)."""
    lines = list(CAPTIONS) + [""]
    lines[line_number - 1] = line
    return lines


FLICKR_BAD_LINES = [
    pytest.param(_with(2, "b.png#3 b three"), 2, "no tab", id="no-tab"),
    pytest.param(_with(2, "b.png\tb three"), 2, "IMAGE_NAME#i", id="no-caption-number"),
    pytest.param(_with(2, "#3\tb three"), 2, "IMAGE_NAME#i", id="no-image-name"),
    pytest.param(_with(2, "b.png#x\tb three"), 2, "'x'", id="caption-number-not-int"),
    pytest.param(_with(2, "b.png#5\tb three"), 2, "'5'", id="caption-number-too-big"),
    pytest.param(_with(2, "b.png#-1\tb three"), 2, "'-1'", id="caption-number-negative"),
    pytest.param(_with(13, "a.png#2\tagain"), 13, "first on line 5", id="duplicate"),
    pytest.param(_with(2, "b.png#3\t   "), 2, "empty caption", id="empty-caption"),
    pytest.param(_with(13, "c.png#0\tonly one"), 13, "'c.png' has 1 captions", id="too-few"),
    pytest.param(_with(1, ""), 3, "'a.png' has 4 captions", id="one-missing"),
]


@pytest.mark.parametrize("lines, line_number, fragment", FLICKR_BAD_LINES)
def test_flickr8k_bad_caption_file(flickr, lines, line_number, fragment):
    captions, images, _ = flickr
    captions.write_text("\n".join(lines))
    with pytest.raises(DatasetFormatError) as excinfo:
        list(read_flickr8k(captions, images))
    _assert_error(excinfo, captions, f"line {line_number}")
    assert fragment in str(excinfo.value)


def test_flickr8k_not_utf8(flickr):
    captions, images, _ = flickr
    captions.write_bytes("\n".join(CAPTIONS[:2]).encode() + b"\n\xff\xfe#0\tx\n")
    with pytest.raises(DatasetFormatError) as excinfo:
        read_flickr8k(captions, images)
    _assert_error(excinfo, captions, "line 3")


def test_flickr8k_checks_whole_file_before_reading_images(flickr, tmp_path):
    captions, _, _ = flickr
    captions.write_text("\n".join([*CAPTIONS, "c.png#0\tlast line"]))
    with pytest.raises(DatasetFormatError, match="'c.png' has 1 captions"):
        read_flickr8k(captions, tmp_path / "no such folder")  # raised on the call itself


@pytest.mark.parametrize("problem", ["missing", "unreadable"])
def test_flickr8k_bad_image(flickr, problem):
    captions, images, _ = flickr
    if problem == "missing":
        (images / "b.png").unlink()
    else:
        (images / "b.png").write_bytes(b"not a PNG")
    samples = read_flickr8k(captions, images)
    assert next(samples).source == "flickr8k:a.png"
    with pytest.raises(DatasetFormatError) as excinfo:
        next(samples)
    _assert_error(excinfo, captions, "line 2")
    assert f"image file {str(images / 'b.png')!r} is {problem}" in str(excinfo.value)


def test_flickr8k_skip_missing_images(flickr):
    captions, images, _ = flickr
    (images / "a.png").unlink()
    samples = read_flickr8k(captions, images, skip_missing_images=True)
    assert [s.source for s in samples] == ["flickr8k:b.png"]
    (images / "b.png").write_bytes(b"not a PNG")  # unreadable is still an error
    with pytest.raises(DatasetFormatError, match="unreadable"):
        list(read_flickr8k(captions, images, skip_missing_images=True))


# --- COCO instances ---------------------------------------------------------------------------

# Image ids not in `images` order, category ids not contiguous, annotations interleaved.
INSTANCES = {
    "info": {"description": "tiny"},
    "images": [
        {"id": 7, "file_name": "a.png", "width": 30, "height": 20, "license": 1},
        {"id": 3, "file_name": "b.png", "width": 16, "height": 16},
        {"id": 5, "file_name": "c.png", "width": 12, "height": 10},
    ],
    "annotations": [
        {"id": 1, "image_id": 7, "category_id": 1, "bbox": [2, 3, 10, 7], "iscrowd": 0},
        {"id": 2, "image_id": 3, "category_id": 47, "bbox": [0.5, 1.25, 4.5, 2.0], "iscrowd": 0},
        {"id": 3, "image_id": 7, "category_id": 1, "bbox": [0, 0, 30, 20], "iscrowd": 1},
        {"id": 4, "image_id": 7, "category_id": 47, "bbox": [20, 10, 5, 5], "iscrowd": 0},
        {"id": 5, "image_id": 3, "category_id": 1, "bbox": [1, 1, 1, 1], "iscrowd": 0},
    ],
    "categories": [
        {"id": 1, "name": "person", "supercategory": "person"},
        {"id": 47, "name": "cup"},
        {"id": 90, "name": "toothbrush"},
    ],
}

BOXES = {
    "coco:a.png": (Box("person", 2, 3, 12, 10), Box("cup", 20, 10, 25, 15)),
    "coco:b.png": (Box("cup", 0.5, 1.25, 5.0, 3.25), Box("person", 1, 1, 2, 2)),
    "coco:c.png": (),
}


@pytest.fixture
def coco(tmp_path):
    images = tmp_path / "val2017"
    images.mkdir()
    written = {}
    for seed, image in enumerate(INSTANCES["images"]):
        name = image["file_name"]
        written[name] = _write_image(images / name, image["height"], image["width"], seed)
    annotations = tmp_path / "instances_val2017.json"
    annotations.write_text(json.dumps(INSTANCES, indent=1))
    return annotations, images, written


def _write_doc(path, doc):
    path.write_text(json.dumps(doc, indent=1))


def test_coco_round_trip(coco):
    annotations, images, written = coco
    samples = list(read_coco_instances(annotations, images))
    assert [s.source for s in samples] == ["coco:a.png", "coco:b.png", "coco:c.png"]
    assert [s.meta["image_id"] for s in samples] == [7, 3, 5]
    for sample in samples:
        assert sample.boxes == BOXES[sample.source]  # crowd annotation 3 skipped
        np.testing.assert_array_equal(sample.image, written[sample.source.removeprefix("coco:")])
        assert sample.references == () and sample.intent is None and sample.suggestion is None
    assert samples[0].boxes[0].area == 70  # x1, y1 exclusive: 10 x 7 pixels


def test_coco_category_filter_and_limit(coco):
    annotations, images, _ = coco
    samples = list(read_coco_instances(annotations, images, categories={"cup"}))
    assert [s.source for s in samples] == ["coco:a.png", "coco:b.png", "coco:c.png"]
    assert [[b.cls for b in s.boxes] for s in samples] == [["cup"], ["cup"], []]
    assert list(read_coco_instances(annotations, images, categories={"toothbrush"}))[0].boxes == ()
    limited = read_coco_instances(annotations, images, limit=2, categories={"person"})
    assert [len(s.boxes) for s in limited] == [1, 1]
    assert list(read_coco_instances(annotations, images, limit=0)) == []
    with pytest.raises(ValueError, match="no such categories: \\['mug'\\]"):
        read_coco_instances(annotations, images, categories={"cup", "mug"})


def _set(path, value):
    """A change to the document: set the value at ``path`` (keys and indices)."""

    def change(doc):
        *parents, last = path
        for key in parents:
            doc = doc[key]
        doc[last] = value

    return change


def _delete(path):
    def change(doc):
        *parents, last = path
        for key in parents:
            doc = doc[key]
        del doc[last]

    return change


def _annotation(**fields):
    return _set(
        ["annotations", 4],
        {"id": 6, "image_id": 3, "category_id": 1, "bbox": [1, 1, 1, 1], "iscrowd": 0} | fields,
    )


COCO_BAD_DOCS = [
    pytest.param(_delete(["categories"]), "top level", "missing key 'categories'", id="no-key"),
    pytest.param(_set(["images"], {}), "images", "expected array, got object", id="not-array"),
    pytest.param(_set(["images", 1], 3), "images[1]", "expected object", id="not-object"),
    pytest.param(
        _delete(["annotations", 3, "bbox"]), "annotations[3]", "field 'bbox'", id="no-bbox"
    ),
    pytest.param(
        _delete(["annotations", 1, "iscrowd"]), "annotations[1]", "'iscrowd'", id="no-iscrowd"
    ),
    pytest.param(_delete(["images", 2, "height"]), "images[2]", "'height'", id="no-height"),
    pytest.param(_delete(["categories", 1, "name"]), "categories[1]", "'name'", id="no-name"),
    pytest.param(
        _set(["images", 0, "width"], "30"), "images[0].width", "got string", id="width-string"
    ),
    pytest.param(
        _set(["images", 0, "width"], 30.0), "images[0].width", "got number", id="width-float"
    ),
    pytest.param(_set(["images", 0, "width"], 0), "images[0].width", "> 0", id="width-zero"),
    pytest.param(
        _set(["images", 1, "file_name"], ""), "images[1].file_name", "empty", id="empty-file-name"
    ),
    pytest.param(_set(["images", 1, "id"], 7), "images[1].id", "images[0]", id="duplicate-image"),
    pytest.param(
        _set(["categories", 2, "id"], 1), "categories[2].id", "duplicate", id="duplicate-category"
    ),
    pytest.param(
        _set(["categories", 2, "name"], 90), "categories[2].name", "got integer", id="name-int"
    ),
    pytest.param(
        _annotation(image_id=None), "annotations[4].image_id", "got null", id="image-id-null"
    ),
    pytest.param(
        _annotation(category_id=True), "annotations[4].category_id", "boolean", id="category-bool"
    ),
    pytest.param(_annotation(bbox="1 1 1 1"), "annotations[4].bbox", "string", id="bbox-string"),
    pytest.param(_annotation(bbox=[1, 1, 1]), "annotations[4].bbox", "[1, 1, 1]", id="bbox-short"),
    pytest.param(_annotation(bbox=[1, "1", 1, 1]), "annotations[4].bbox", "numbers", id="bbox-str"),
    pytest.param(_annotation(bbox=[1, 1, float("nan"), 1]), "annotations[4].bbox", "nan", id="nan"),
    pytest.param(_annotation(bbox=[-1, 1, 1, 1]), "annotations[4].bbox", "negative", id="bbox-x<0"),
    pytest.param(_annotation(bbox=[1, 1, 1, -2]), "annotations[4].bbox", "> 0", id="bbox-h<0"),
    pytest.param(_annotation(bbox=[1, 1, 0, 1]), "annotations[4].bbox", "> 0", id="bbox-w=0"),
    pytest.param(
        _annotation(bbox=[1, 1, 1, 0], iscrowd=1), "annotations[4].bbox", "> 0", id="crowd-h=0"
    ),
    pytest.param(_annotation(iscrowd=2), "annotations[4].iscrowd", "0 or 1", id="iscrowd-2"),
    pytest.param(_annotation(image_id=4), "annotations[4].image_id", "id 4", id="unknown-image"),
    pytest.param(
        _annotation(category_id=2), "annotations[4].category_id", "id 2", id="unknown-category"
    ),
]


@pytest.mark.parametrize("change, where, fragment", COCO_BAD_DOCS)
def test_coco_bad_annotations(coco, change, where, fragment):
    annotations, images, _ = coco
    doc = copy.deepcopy(INSTANCES)
    change(doc)
    _write_doc(annotations, doc)
    with pytest.raises(DatasetFormatError) as excinfo:
        read_coco_instances(annotations, images)  # raised on the call, before any image is read
    _assert_error(excinfo, annotations, where)
    assert fragment in str(excinfo.value)


def test_coco_top_level_not_an_object(coco):
    annotations, images, _ = coco
    _write_doc(annotations, [INSTANCES])
    with pytest.raises(DatasetFormatError) as excinfo:
        read_coco_instances(annotations, images)
    _assert_error(excinfo, annotations, "top level")


def test_coco_invalid_json(coco):
    annotations, images, _ = coco
    annotations.write_text('{\n "images": [\n  {"id": 1,}\n ]\n}')
    with pytest.raises(DatasetFormatError, match="invalid JSON") as excinfo:
        read_coco_instances(annotations, images)
    _assert_error(excinfo, annotations, "line 3 col 12")


@pytest.mark.parametrize("problem", ["missing", "unreadable", "wrong-size"])
def test_coco_bad_image(coco, problem):
    annotations, images, _ = coco
    if problem == "missing":
        (images / "b.png").unlink()
    elif problem == "unreadable":
        (images / "b.png").write_bytes(b"not a PNG")
    else:
        _write_image(images / "b.png", 16, 15, 0)
    samples = read_coco_instances(annotations, images)
    assert next(samples).source == "coco:a.png"
    with pytest.raises(DatasetFormatError) as excinfo:
        next(samples)
    _assert_error(excinfo, annotations, "images[1]")
    message = str(excinfo.value)
    assert repr(str(images / "b.png")) in message
    assert ("15x16 pixels, file says 16x16" if problem == "wrong-size" else problem) in message


def test_coco_skip_empty_boxes(coco):
    annotations, images, _ = coco
    doc = copy.deepcopy(INSTANCES)
    doc["annotations"][4]["bbox"] = [1, 1, 1, 0]  # as in instances_train2017.json
    _write_doc(annotations, doc)
    samples = list(read_coco_instances(annotations, images, skip_empty_boxes=True))
    assert samples[1].boxes == (Box("cup", 0.5, 1.25, 5.0, 3.25),)
    doc["annotations"][4]["bbox"] = [1, 1, 1, -1]  # a negative size is still an error
    _write_doc(annotations, doc)
    with pytest.raises(DatasetFormatError, match="> 0"):
        read_coco_instances(annotations, images, skip_empty_boxes=True)
