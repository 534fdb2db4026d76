"""The image encoder's spatial softmax: expected coordinates of each channel's activation."""

import jax
import jax.numpy as jnp
import numpy as np

from ctco.agents.networks import ImageEncoder, spatial_softmax


def test_a_single_peak_gives_its_coordinates():
    features = np.zeros((5, 9, 2), np.float32)
    features[1, 6, 0] = 50.0  # channel 0 peaks at row 1, column 6
    features[4, 0, 1] = 50.0  # channel 1 at row 4, column 0
    x0, x1, y0, y1 = np.asarray(spatial_softmax(jnp.asarray(features)))
    columns, rows = np.linspace(-1, 1, 9), np.linspace(-1, 1, 5)
    np.testing.assert_allclose([x0, y0], [columns[6], rows[1]], atol=1e-6)
    np.testing.assert_allclose([x1, y1], [columns[0], rows[4]], atol=1e-6)


def test_flat_features_give_the_centre():
    out = np.asarray(spatial_softmax(jnp.ones((2, 6, 8, 3))))
    assert out.shape == (2, 6)
    np.testing.assert_allclose(out, 0.0, atol=1e-6)


def test_the_encoder_maps_a_camera_image_to_keypoints_in_the_unit_box():
    encoder = ImageEncoder()
    image = jnp.asarray(np.random.default_rng(0).integers(0, 256, (3, 60, 80, 3), np.uint8))
    params = encoder.init(jax.random.PRNGKey(0), image)
    keypoints = np.asarray(encoder.apply(params, image))
    assert keypoints.shape == (3, 64)
    assert np.all(np.abs(keypoints) <= 1.0)
