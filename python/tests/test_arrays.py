"""Arrays in and out: views of strided input without a copy, outputs that own their memory and
outlive their inputs, no reference leaks, and clear exceptions for what is refused."""
import gc
import sys

import numpy as np
import pytest

import parvis


def test_output_owns_its_memory_and_outlives_the_inputs(pair):
    left, right = pair[0].copy(), pair[1].copy()
    d = parvis.stereo_cvf(left, right, num_disparities=16)
    expected = d.copy()
    del left, right
    gc.collect()
    # The array's base is the capsule holding the C++ image: nothing else keeps it alive.
    assert d.base is not None and type(d.base).__name__ == "PyCapsule"
    np.testing.assert_array_equal(d, expected)
    del expected
    gc.collect()
    assert np.isfinite(d).all() and d.max() <= 15


def test_read_image_array_outlives_everything(tmp_path):
    img = np.arange(30 * 20, dtype=np.uint16).reshape(30, 20)
    parvis.write_png(str(tmp_path / "a.png"), img)
    back = parvis.read_image(str(tmp_path / "a.png"))
    (tmp_path / "a.png").unlink()
    gc.collect()
    assert back.dtype == np.uint16
    np.testing.assert_array_equal(back, img)


def test_no_reference_leaks(pair):
    left, right = pair[0].copy(), pair[1].copy()
    before = (sys.getrefcount(left), sys.getrefcount(right))
    for _ in range(5):
        parvis.stereo_ssd(left, right, num_disparities=16)
        parvis.harris(left)
        with pytest.raises(ValueError):
            parvis.stereo_ssd(left, right, num_disparities=0)
    gc.collect()
    assert (sys.getrefcount(left), sys.getrefcount(right)) == before
    d = parvis.stereo_ssd(left, right, num_disparities=16)
    assert sys.getrefcount(d) == 2  # d and getrefcount's argument


def test_strided_views_are_read_where_they_lie(pair):
    # A crop of a bigger image (row stride > row bytes) and a view with an offset start: the
    # same results as on a compact copy.
    left, right = pair
    crop_l, crop_r = left[20:200, 30:330], right[20:200, 30:330]
    assert not crop_l.flags.c_contiguous
    np.testing.assert_array_equal(parvis.stereo_cvf(crop_l, crop_r, num_disparities=16),
                                  parvis.stereo_cvf(crop_l.copy(), crop_r.copy(), num_disparities=16))
    grey = np.ascontiguousarray(left[..., 1])
    np.testing.assert_array_equal(parvis.harris(grey[5:-5, 7:-3]), parvis.harris(grey[5:-5, 7:-3].copy()))


def test_bgr_equals_rgb(pair):
    left, right = pair
    bgr_l, bgr_r = left[..., ::-1], right[..., ::-1]  # what cv2.imread gives, as a view
    with pytest.raises(ValueError, match="adjacent"):
        parvis.stereo_cvf(bgr_l, bgr_r)  # a reversed channel axis is not RGB pixels
    bgr_l, bgr_r = np.ascontiguousarray(bgr_l), np.ascontiguousarray(bgr_r)
    np.testing.assert_array_equal(
        parvis.stereo_cvf(bgr_l, bgr_r, num_disparities=16, color="bgr"),
        parvis.stereo_cvf(left, right, num_disparities=16))
    np.testing.assert_array_equal(parvis.harris(bgr_l, color="bgr"), parvis.harris(left))
    boxes_bgr = parvis.hog_detect(bgr_l, color="bgr")[0]
    np.testing.assert_array_equal(boxes_bgr, parvis.hog_detect(left)[0])


def test_float_and_uint16_round_trip(tmp_path):
    f = np.linspace(-3, 7, 12 * 9, dtype=np.float32).reshape(12, 9)
    f[3, 4] = np.inf
    parvis.write_pfm(str(tmp_path / "f.pfm"), f)
    np.testing.assert_array_equal(parvis.read_image(str(tmp_path / "f.pfm")), f)
    rgb16 = (np.arange(4 * 5 * 3, dtype=np.uint16) * 1000).reshape(4, 5, 3)
    parvis.write_png(str(tmp_path / "c.png"), rgb16)
    np.testing.assert_array_equal(parvis.read_image(str(tmp_path / "c.png")), rgb16)


BAD_IMAGES = [
    (None, TypeError, "got None"),
    ([[1, 2], [3, 4]], TypeError, "got list"),
    (np.zeros((40, 40), np.float32), TypeError, "dtype must be uint8"),
    (np.zeros((40, 40), np.int8), TypeError, "dtype must be uint8"),
    (np.zeros((40,), np.uint8), ValueError, r"shape must be \(H, W\) or \(H, W, 3\), got \(40,\)"),
    (np.zeros((40, 40, 4), np.uint8), ValueError, r"got \(40, 40, 4\)"),
    (np.zeros((0, 40), np.uint8), ValueError, "must be"),
    (np.zeros((40, 80), np.uint8)[:, ::2], ValueError, "adjacent"),
    (np.zeros((40, 40), np.uint8)[::-1], ValueError, "positive stride"),
]


@pytest.mark.parametrize("image,exc,match", BAD_IMAGES,
                         ids=[f"{type(i).__name__}-{getattr(i, 'dtype', '')}-{getattr(i, 'shape', '')}"
                              for i, _, _ in BAD_IMAGES])
def test_bad_images_raise_clear_errors(image, exc, match):
    for call in (lambda: parvis.harris(image),
                 lambda: parvis.stereo_ssd(image, image),
                 lambda: parvis.stereo_cvf(image, image),
                 lambda: parvis.hog_detect(image)):
        with pytest.raises(exc, match=match):
            call()


def test_bad_options_raise_value_error_with_the_library_message(pair):
    left, right = pair
    with pytest.raises(ValueError, match="num_disparities must be in"):
        parvis.stereo_cvf(left, right, num_disparities=5000)
    with pytest.raises(ValueError, match="window"):
        parvis.stereo_ssd(left, right, window=4)
    with pytest.raises(ValueError, match="color must be"):
        parvis.harris(left, color="xyz")
    with pytest.raises(ValueError, match="size|same"):
        parvis.stereo_cvf(left, right[:100], num_disparities=16)
    with pytest.raises(ValueError, match="return_right=True needs lr_check"):
        parvis.stereo_ssd(left, right, return_right=True)
    with pytest.raises(ValueError, match="pts1 and pts2"):
        parvis.homography(np.zeros((5, 2)), np.zeros((6, 2)))
    with pytest.raises(TypeError, match="float32 or float64"):
        parvis.homography(np.zeros((5, 2), np.int32), np.zeros((5, 2), np.int32))
    with pytest.raises(ValueError, match="threads|num_workers|must be"):
        parvis.Executor(threads=-1)
    with pytest.raises(TypeError):
        parvis.stereo_cvf(left, right, no_such_option=1)


def test_io_errors_are_oserror(tmp_path):
    with pytest.raises(OSError, match="not found"):
        parvis.read_image(str(tmp_path / "missing.png"))
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    with pytest.raises(OSError, match="bad.png"):
        parvis.read_image(str(tmp_path / "bad.png"))
    with pytest.raises(OSError):
        parvis.write_png(str(tmp_path / "no" / "such" / "dir.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(TypeError, match="float32"):
        parvis.write_pfm(str(tmp_path / "x.pfm"), np.zeros((4, 4), np.uint8))
    with pytest.raises(OSError):
        parvis.HogModel.load(str(tmp_path / "missing.txt"))


def test_homography_none_when_not_found():
    H, mask, stats = parvis.homography(np.zeros((3, 2)), np.zeros((3, 2)))
    assert H is None and not mask.any() and not stats["found"]
    assert stats["failure"] == "too_few_correspondences" and stats["failure_reason"]


def test_out_receives_the_disparity(pair):
    left, right = pair
    out = np.full(left.shape[:2], -1, np.float32)
    r = parvis.stereo_ssd(left, right, num_disparities=16, out=out)
    assert r is out
    np.testing.assert_array_equal(out, parvis.stereo_ssd(left, right, num_disparities=16))
    big = np.zeros((left.shape[0], left.shape[1] + 8), np.float32)
    r = parvis.stereo_cvf(left, right, num_disparities=16, out=big[:, 4:-4])  # a strided view
    np.testing.assert_array_equal(big[:, 4:-4], parvis.stereo_cvf(left, right, num_disparities=16))
    assert not big[:, :4].any() and not big[:, -4:].any()  # nothing written outside the view
    with pytest.raises(ValueError, match="shape must be"):
        parvis.stereo_ssd(left, right, num_disparities=16, out=out[:10])
    with pytest.raises(TypeError, match="float32"):
        parvis.stereo_ssd(left, right, num_disparities=16, out=out.astype(np.float64))
    out.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        parvis.stereo_ssd(left, right, num_disparities=16, out=out)
