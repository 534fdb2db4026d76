"""The population learner: each seed that owes updates gets exactly its own, the others none."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ctco.agents.learner import (
    BUFFERS,
    MAX_UPDATES_PER_CALL,
    PopulationLearner,
    buffer_length,
    lanes,
    over_seeds,
    updates_per_call,
)


def counting_step(state, batch):
    """A toy update: adds the batch's mean to ``w`` and counts itself."""
    new = {"w": state["w"] + batch["x"].mean(), "n": state["n"] + 1}
    return new, {"w": new["w"]}


def population(size):
    return {"w": jnp.arange(size, dtype=jnp.float32), "n": jnp.zeros(size, jnp.int32)}


def test_only_the_members_are_updated_and_the_others_are_untouched():
    learner = PopulationLearner(counting_step)
    batches = {"x": np.ones((4, 2, 3), np.float32) * np.array([1.0, 10.0])[None, :, None]}
    state, metrics = learner.update(population(5), batches, np.array([1, 3]), 5)
    np.testing.assert_array_equal(np.asarray(state["n"]), [0, 4, 0, 4, 0])
    np.testing.assert_allclose(np.asarray(state["w"]), [0, 1 + 4, 2, 3 + 40, 4])
    # the mean over each member's four updates of its running w; NaN for the others
    np.testing.assert_allclose(metrics["w"][[1, 3]], [1 + 2.5, 3 + 25])
    assert np.isnan(metrics["w"][[0, 2, 4]]).all()


def test_a_full_population_and_a_member_alone_give_the_same_result():
    learner = PopulationLearner(counting_step)
    x = np.random.default_rng(0).normal(size=(1, 3, 8)).astype(np.float32)
    together, _ = learner.update(population(3), {"x": x}, np.arange(3), 3)
    alone, _ = learner.update(population(3), {"x": x[:, 2:]}, np.array([2]), 3)
    # exact only because the toy step is one addition: a real update alone (no vmap) rounds
    # differently from the same update among others
    assert float(together["w"][2]) == float(alone["w"][2])


def batch_dimensions_of_products(fn, *args):
    """The batch dimensions of every matrix product in ``fn``'s traced program (inside loops
    and gradients too)."""

    def products(jaxpr):
        for eqn in jaxpr.eqns:
            if eqn.primitive.name == "dot_general":
                yield eqn.params["dimension_numbers"][1]
            for param in eqn.params.values():
                inner = getattr(param, "jaxpr", param)
                if hasattr(inner, "eqns"):
                    yield from products(inner)

    return list(products(jax.make_jaxpr(fn)(*args).jaxpr))


def test_one_seed_runs_its_own_products_and_a_population_the_vmapped_ones():
    def layer(w, x):
        return {"y": jnp.tanh(x @ w), "norm": jnp.sum(w**2)}

    rng = np.random.default_rng(0)
    w, x = rng.normal(size=(3, 4, 5)).astype(np.float32), rng.normal(size=(3, 8, 4))
    x = x.astype(np.float32)
    for seeds in (1, 3):
        ours, vmapped = (
            over_seeds(layer)(w[:seeds], x[:seeds]),
            jax.vmap(layer)(w[:seeds], x[:seeds]),
        )
        for name in ("y", "norm"):
            assert ours[name].shape == vmapped[name].shape
            np.testing.assert_allclose(ours[name], vmapped[name], rtol=1e-6)
    assert batch_dimensions_of_products(over_seeds(layer), w[:1], x[:1]) == [((), ())]
    assert batch_dimensions_of_products(over_seeds(layer), w, x) == [((0,), (0,))]


def regression_step(state, batch):
    """A gradient step of least squares: a matrix product per update, as in a real learner."""
    grad = jax.grad(lambda w: jnp.mean((batch["x"] @ w - batch["y"]) ** 2))(state["w"])
    new = {"w": state["w"] - 0.1 * grad, "n": state["n"] + 1}
    return new, {"w_norm": jnp.sum(new["w"] ** 2)}


def test_a_seed_alone_learns_as_in_a_vmapped_scan_without_batched_products():
    rng = np.random.default_rng(1)
    state = {
        "w": jnp.asarray(rng.normal(size=(1, 4, 2)), jnp.float32),
        "n": jnp.zeros(1, jnp.int32),
    }
    x = rng.normal(size=(16, 1, 32, 4)).astype(np.float32)
    batches = {"x": x, "y": (x @ np.ones((4, 2), np.float32)).astype(np.float32)}
    reference = jax.jit(lambda s, b: jax.lax.scan(jax.vmap(regression_step), s, b))(state, batches)
    learner = PopulationLearner(regression_step)
    products = batch_dimensions_of_products(learner._run_all, state, batches, np.int32(16))
    assert len(products) == 2 and all(dims == ((), ()) for dims in products)  # forward, gradient
    vmapped = batch_dimensions_of_products(
        lambda s, b: jax.lax.scan(jax.vmap(regression_step), s, b), state, batches
    )
    assert len(vmapped) == 2 and all(dims[0] != () for dims in vmapped)
    learned, metrics = learner.update(state, batches, np.array([0]), 1)
    np.testing.assert_allclose(learned["w"], reference[0]["w"], rtol=1e-5)
    np.testing.assert_array_equal(learned["n"], [16])
    np.testing.assert_allclose(metrics["w_norm"], reference[1]["w_norm"].mean(0), rtol=1e-5)


@pytest.mark.parametrize("seeds", [1, 2])
def test_a_seed_learns_the_same_bits_in_calls_of_one_update_as_in_one_call(seeds):
    """One call of 20 updates (a buffer of 64, 44 of it padding), 20 calls of one (a buffer of
    1) and calls of 4 and 16 (buffers of 16): the same bits, alone and in a population of two."""
    from ctco.experiments.speed import filled_agent

    agent = filled_agent("sac", "point_mass", 50, seeds, rows=100, batch=64, hidden=(32, 32))
    members = np.arange(seeds)
    batches = agent.replay.sample(members, agent.seeds, agent.updates, 20, 64)
    start = jax.tree.map(np.array, agent.state)
    programs_before = agent.learner.programs()  # shared with agents of other seed counts
    results = []
    for groups in ([20], [1] * 20, [4, 16]):
        state, done, losses = jax.tree.map(jnp.array, start), 0, []
        for n in groups:
            some = {k: v[done : done + n] for k, v in batches.items()}
            state, metrics = agent.learner.update(state, some, members, seeds)
            done += n
            losses.append(metrics["critic_loss"] * n)
        results.append((state, np.sum(losses, axis=0) / 20))
    for state, loss in results[1:]:
        for a, b in zip(jax.tree.leaves(results[0][0]), jax.tree.leaves(state), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        np.testing.assert_allclose(loss, results[0][1], rtol=1e-6)  # means of the same losses
    assert agent.learner.programs() - programs_before == 3  # buffers of 64, 1 and 16


def test_a_call_runs_the_whole_debt_up_to_64_in_the_shortest_buffer_that_holds_it():
    assert [updates_per_call(n) for n in (0, 1, 3, 7, 16, 17, 64, 1000)] == [
        1, 1, 3, 7, 16, 17, 64, 64
    ]  # fmt: skip
    assert [buffer_length(n) for n in (1, 2, 16, 17, 64)] == [1, 16, 16, 64, 64]
    assert tuple(sorted(BUFFERS)) == BUFFERS and BUFFERS[-1] == MAX_UPDATES_PER_CALL
    for bad in (0, 65):
        with pytest.raises(ValueError, match=f"1 to 64 updates, got {bad}"):
            buffer_length(bad)


def test_the_padding_is_never_read_and_metrics_average_the_updates_run():
    learner = PopulationLearner(counting_step)
    x = np.ones((3, 2, 4), np.float32)
    state, metrics = learner.update(population(2), {"x": x}, np.arange(2), 2)
    np.testing.assert_array_equal(np.asarray(state["n"]), [3, 3])  # 3 steps in a buffer of 16
    np.testing.assert_allclose(np.asarray(state["w"]), [3, 4])
    np.testing.assert_allclose(metrics["w"], [2, 3])  # (1 + 2 + 3) / 3 and (2 + 3 + 4) / 3


def test_a_call_for_some_seeds_runs_a_power_of_two_lanes_and_leaves_the_rest_untouched():
    assert [lanes(m, 30) for m in (1, 2, 3, 5, 8, 9, 16, 17, 29)] == [1, 2, 4, 8, 8, 16, 16, 30, 30]
    assert [lanes(m, 6) for m in (1, 3, 4, 5)] == [1, 4, 4, 6]
    learner = PopulationLearner(counting_step)
    x = np.random.default_rng(1).normal(size=(4, 3, 5)).astype(np.float32)
    state, metrics = learner.update(population(7), {"x": x}, np.array([0, 4, 6]), 7)  # 4 lanes
    np.testing.assert_array_equal(np.asarray(state["n"]), [4, 0, 0, 0, 4, 0, 4])
    expected = np.arange(7, dtype=np.float32)
    expected[[0, 4, 6]] += x.mean(axis=2).sum(axis=0)
    np.testing.assert_allclose(np.asarray(state["w"]), expected, rtol=1e-6)
    assert np.isnan(metrics["w"][[1, 2, 3, 5]]).all() and np.isfinite(metrics["w"][[0, 4, 6]]).all()


def test_member_counts_of_one_bucket_share_one_program():
    learner = PopulationLearner(counting_step)
    x = np.ones((1, 8, 2), np.float32)
    for members in ([0, 1, 2], [3, 4, 5, 6], [1, 3, 5], [9, 10, 11, 12]):  # 3 and 4: 4 lanes
        learner.update(population(16), {"x": x[:, : len(members)]}, np.array(members), 16)
    assert learner.programs() == 1
    learner.update(population(16), {"x": x[:, :5]}, np.arange(5), 16)  # 8 lanes
    assert learner.programs() == 2


def compile_events(run):
    """The names of the compilation events JAX reports while ``run()`` runs."""
    events = []

    def listen(name, seconds, **kwargs):
        events.append(name)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        run()
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    return [e for e in events if e.startswith("/jax/core/compile/")]


def test_compiled_ahead_the_first_update_compiles_nothing_and_compiling_ran_nothing():
    learner = PopulationLearner(counting_step)
    state, x = population(3), np.full((4, 3, 2), 2.0, np.float32)
    shapes = {"x": jax.ShapeDtypeStruct((16, 3, 2), x.dtype)}  # 4 updates: a buffer of 16
    assert "/jax/core/compile/backend_compile_duration" in compile_events(
        lambda: learner.compile_all(state, shapes)
    )
    np.testing.assert_array_equal(np.asarray(state["n"]), [0, 0, 0])  # nothing ran
    results = []
    first_update = lambda: results.append(learner.update(state, {"x": x}, np.arange(3), 3))  # noqa: E731
    assert compile_events(first_update) == []
    np.testing.assert_array_equal(np.asarray(results[0][0]["n"]), [4, 4, 4])
