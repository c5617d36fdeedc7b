"""The door detector on synthetic images (exact answers) and on rendered corridor images."""

from __future__ import annotations

import numpy as np
import pytest

from probrob.corridor.detector import DoorDetector, detect_door, door_mask

K = np.array([[76.27, 0.0, 63.5], [0.0, 76.27, 47.5], [0.0, 0.0, 1.0]])
DOOR = (0.55, 0.33, 0.15)
WALL = (215, 213, 205)


def image_with(rect=None, color=DOOR, width=128, height=96):
    img = np.empty((height, width, 3), np.uint8)
    img[:] = WALL
    if rect is not None:
        u0, u1, v0, v1 = rect
        img[v0:v1, u0:u1] = np.rint(np.array(color) * 255).astype(np.uint8)
    return img


def test_door_offset_from_centroid_exactly():
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    obs = det.detect(image_with((50, 100, 0, 96)))     # columns 50..99, centroid 74.5
    assert obs.door_visible
    np.testing.assert_allclose(obs.offset, (74.5 - 63.5) * 1.17 / 76.27, rtol=1e-9)
    obs = detect_door(image_with((20, 70, 0, 96)), K, 1.17, DOOR, tol=12.0)
    np.testing.assert_allclose(obs.offset, (44.5 - 63.5) * 1.17 / 76.27, rtol=1e-9)


def test_door_cut_by_border_has_no_offset():
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    obs = det.detect(image_with((0, 80, 0, 96)))
    assert obs.door_visible and obs.offset is None
    obs = det.detect(image_with((40, 128, 0, 96)))
    assert obs.door_visible and obs.offset is None


def test_off_axis_door_and_small_patches_are_not_visible():
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    assert not det.detect(image_with((80, 120, 0, 96))).door_visible     # door beside the axis
    assert not det.detect(image_with((40, 90, 10, 50))).door_visible     # door-coloured, < half column
    assert not det.detect(image_with()).door_visible


@pytest.mark.parametrize("color", [(0.80, 0.12, 0.12), (0.90, 0.80, 0.10), (0.15, 0.55, 0.22),
                                   (0.15, 0.30, 0.75), (0.36, 0.33, 0.30)])
def test_other_colours_are_ignored(color):
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    assert not det.detect(image_with((40, 90, 0, 96), color=color)).door_visible


def test_hue_band_wraps_around_red():
    red = (0.9, 0.05, 0.1)                                  # hue just below 360 degrees
    img = image_with((40, 90, 0, 96), color=(0.9, 0.1, 0.05))   # hue just above 0
    assert door_mask(img, red, hue_tol_deg=10).sum() == 50 * 96
    assert door_mask(img, DOOR, hue_tol_deg=10).sum() == 0


@pytest.mark.parametrize("bad", [np.zeros((96, 128), np.uint8), np.zeros((96, 128, 3), np.float32),
                                 np.zeros((96, 128, 4), np.uint8), [[0, 0, 0]]])
def test_bad_images_raise(bad):
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    with pytest.raises(ValueError, match="rgb"):
        det.detect(bad)


@pytest.mark.parametrize("shape, turned", [((128, 96, 3), True), ((96, 170, 3), False),
                                           ((60, 128, 3), False), ((48, 64, 3), False)])
def test_images_of_another_shape_than_the_camera_raise(shape, turned):
    """K's principal point (63.5, 47.5) is the centre of a 96 x 128 image: a transposed one
    (door columns read as rows) or one of another camera is refused, naming the shape."""
    det = DoorDetector(K, wall_distance_m=1.17, door_color=DOOR)
    with pytest.raises(ValueError, match=r"rgb: expected an image of about 96 x 128 pixels") \
            as info:
        det.detect(np.zeros(shape, np.uint8))
    assert str(shape) in str(info.value) and ("transposed" in str(info.value)) == turned
    assert not det.detect(np.full((97, 126, 3), 200, np.uint8)).door_visible   # a pixel off


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="camera_K"):
        DoorDetector(np.eye(2), 1.0, DOOR)
    with pytest.raises(ValueError, match="wall_distance_m"):
        DoorDetector(K, -1.0, DOOR)
    with pytest.raises(ValueError, match="door_color"):
        DoorDetector(K, 1.0, (2.0, 0.0, 0.0))


# -- on rendered corridor images ------------------------------------------------------------

def render_at(scenario, x):
    return scenario.observe_at(x)[0]


def test_rendered_door_in_front_is_seen_with_its_offset(corridor):
    for door in corridor.corridor_map.door_centers:
        for shift in (-0.3, 0.0, 0.22):
            obs = render_at(corridor, door - shift)
            assert obs.door_visible
            assert obs.offset == pytest.approx(shift, abs=0.02)


def test_rendered_between_doors_and_posters_not_seen(corridor):
    posters = [b.position[0] for b in corridor.world.spec.bodies
               if b.group == "poster" and b.position[1] > 0]
    assert len(posters) >= 4
    doors = corridor.corridor_map.doors
    gaps = (doors[:-1] + doors[1:]) / 2
    for x in [*posters, *gaps]:
        assert np.min(np.abs(doors - x)) > 0.6              # really between doors
        assert not render_at(corridor, x).door_visible
