"""The residual imitator: the tracking controller at the start, PPO raises its reward,
checkpoints as named teachers (``residual:PATH``), its commands."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_bench.checkpoint import load_checkpoint
from simxr_bench.cli import main
from simxr_bench.eval.imitation import ImitatorSpec
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.teachers.ppo.policy import ActorCritic, Checkpoint, PolicyConfig
from simxr_bench.teachers.registry import make_teacher
from simxr_bench.teachers.residual.checkpoint import ResidualCheckpoint
from simxr_bench.teachers.residual.config import RESIDUAL_PPO, ResidualConfig, ResidualTraining
from simxr_bench.teachers.residual.imitator import ResidualControllers, ResidualImitator, act_batch
from simxr_bench.teachers.residual.trainer import ResidualTrainer
from simxr_bench.teachers.tracking import TrackingController
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.importers.import_motions import BuiltinSpec, import_motions


@pytest.fixture(scope="module")
def env() -> HumanoidEnv:
    return HumanoidEnv()


@pytest.fixture(scope="module")
def walk(env):
    return env.reference_for(generate_clip("walk", seed=0, duration=2.0), "walk")


def _same(a, b) -> bool:
    if (a.residual is None) != (b.residual is None):
        return False
    return np.array_equal(a.pd_targets, b.pd_targets) and (a.residual is None or np.array_equal(a.residual, b.residual))


@pytest.mark.parametrize(
    "config",
    [ResidualConfig(hidden=(64,)), ResidualConfig(hidden=(64,), learn_residual_scale=True, residual_bound=0.0)],
    ids=["corrections", "with-residual-scale-bound-0"],
)
def test_untrained_is_the_tracking_controller_to_the_bit(env, walk, config):
    """Zero last layer: over a whole rollout the actions are the controller's, bit for bit."""
    tracking = TrackingController(env.humanoid, config.residual_bound)
    residual = ResidualImitator(ResidualCheckpoint.fresh(config), env.humanoid)
    state = env.reset(walk, 0)
    tracking.reset()
    residual.reset()
    steps = 0
    while True:
        ref_next = walk.frame(env.frame + 1)
        a, b = tracking.act(state, ref_next), residual.act(state, ref_next)
        assert _same(a, b), f"step {steps}"
        step = env.step(a.pd_targets, a.residual)
        state, steps = step.state, steps + 1
        if step.done:
            break
    assert steps == walk.num_frames - 1
    assert residual.stats() == tracking.stats()


def test_batched_forward_gives_each_environment_its_controller(env, walk):
    """One network forward for three environments in different states: each gets its own
    controller's action (the path of the trainer and the speed benchmark)."""
    config = ResidualConfig(hidden=(64,))
    model = ResidualCheckpoint.fresh(config).model
    controllers = ResidualControllers(config, 3, env.humanoid)
    frames = [0, 7, 20]
    states = [env.reset(walk, f) for f in frames]  # the readouts stay valid (copies)
    refs = [walk.frame(f + 1) for f in frames]
    out = act_batch(model, controllers, states, refs)
    for i, (state, ref) in enumerate(zip(states, refs)):
        alone = TrackingController(env.humanoid, config.residual_bound).act(state, ref)
        assert np.array_equal(out.pd_targets[i], alone.pd_targets)
        assert np.array_equal(out.residual[i], alone.residual)


# PPO on one fixed clip, seeded. The learned factor on the residual bound is what a few
# iterations can learn: its reward signal (the residual's cost, paid in the step) is
# immediate and one-dimensional, while 69 corrections need far more samples than a test
# has. gamma 0 for the same reason; small corrections with wide exploration keep their
# untrained drift from masking it. lr = 0 is the control: the same rollouts, no learning.
RAISE_POLICY = ResidualConfig(hidden=(64,), action_scale=0.02, learn_residual_scale=True, init_log_std=0.6)
RAISE_PPO = replace(
    RESIDUAL_PPO, iterations=12, num_envs=4, workers=0, steps_per_env=32, epochs=4, minibatch=32, lr=1e-3, gamma=0.0
)
RAISE_COST = 2.0


@pytest.fixture(scope="module")
def runs():
    clip = {"arm_raise": generate_clip("arm_raise", seed=0, duration=3.0)}
    out = {}
    for name, lr in (("learning", RAISE_PPO.lr), ("control", 0.0)):
        training = ResidualTraining(replace(RAISE_PPO, lr=lr), residual_cost=RAISE_COST, critic_warmup=2)
        out[name] = ResidualTrainer(clip, training, RAISE_POLICY).train()
    return out


def _rise(ckpt: ResidualCheckpoint) -> float:
    rewards = [h["mean_reward"] for h in ckpt.history]
    return float(np.mean(rewards[-3:]) - np.mean(rewards[:3]))


def test_a_few_ppo_iterations_raise_the_reward(runs):
    learning, control = runs["learning"], runs["control"]
    assert learning.iteration == control.iteration == 12 and learning.samples == 12 * 4 * 32
    assert [h["mean_reward"] for h in learning.history[:3]] == [h["mean_reward"] for h in control.history[:3]]
    assert _rise(control) < 0.01  # without learning: the same policy's rollouts, fluctuating
    assert _rise(learning) > 0.02  # measured 0.040 (control 0.004)
    first, last = learning.history[0]["residual_force"], learning.history[-1]["residual_force"]
    assert last < 0.5 * first  # it learned to use less of the residual it pays for


def test_checkpoint_is_a_named_teacher_with_the_same_actions(runs, env, walk, tmp_path):
    trained = runs["learning"]
    path = trained.save(tmp_path / "residual.pt")
    named = make_teacher(f"residual:{path}", env.humanoid, residual_bound=trained.config.residual_bound)
    spec = ImitatorSpec("residual", trained.config.residual_bound, str(path)).build(env.humanoid)
    in_memory = ResidualImitator(trained, env.humanoid)
    tracking = TrackingController(env.humanoid, trained.config.residual_bound)
    assert isinstance(named, ResidualImitator) and named.checkpoint.iteration == trained.iteration
    state = env.reset(walk, 0)
    differs = False
    for t in range(5):
        ref_next = walk.frame(t + 1)
        a = in_memory.act(state, ref_next)
        assert _same(a, named.act(state, ref_next)) and _same(a, spec.act(state, ref_next))
        differs |= not _same(a, tracking.act(state, ref_next))
        state = env.step(a.pd_targets, a.residual).state
    assert differs  # trained: not the controller any more


def test_bad_checkpoints_are_one_line_errors(tmp_path):
    for path, problem in (
        (tmp_path / "missing.pt", "not found"),
        (tmp_path / "junk.pt", "not a readable checkpoint"),
        (tmp_path / "ppo.pt", "holds a 'ppo' model"),
    ):
        if path.name == "junk.pt":
            path.write_bytes(b"not a checkpoint")
        elif path.name == "ppo.pt":
            cfg = PolicyConfig(hidden=(8,))
            Checkpoint(cfg, ActorCritic(cfg)).save(path)
        with pytest.raises(InputError, match=problem) as err:
            make_teacher(f"residual:{path}")
        assert "\n" not in str(err.value) and str(path) in str(err.value)
    with pytest.raises(ValueError, match="needs a checkpoint"):
        make_teacher("residual")
    res = CliRunner().invoke(
        main, ["eval", "imitator", "--motions", str(tmp_path), "--imitator", f"residual:{tmp_path / 'missing.pt'}"]
    )
    assert res.exit_code == 2 and res.output.strip() == f"error: {tmp_path / 'missing.pt'}: checkpoint not found"


def test_commands_train_and_evaluate(tmp_path):
    lib = tmp_path / "lib"
    import_motions("builtin", lib, [], builtin=BuiltinSpec(("walk",), 1, 0, 2.0), progress=False)
    ckpt = tmp_path / "residual.pt"
    runner = CliRunner()
    train = ["train", "imitator", "--kind", "residual", "--motions", str(lib), "--split", "all", "--out", str(ckpt)]
    small = ["--iterations", "2", "--envs", "2", "--workers", "0", "--steps", "4", "--critic-warmup", "1", "--quiet"]
    res = runner.invoke(main, [*train, *small, "--init-log-std", "-2.5"])
    assert res.exit_code == 0, res.output
    assert "2 iterations, 16 samples" in res.output and ResidualCheckpoint.load(ckpt).iteration == 2
    assert ResidualCheckpoint.load(ckpt).config.init_log_std == -2.5
    res = runner.invoke(main, [*train, *small, "--resume"])
    assert res.exit_code == 0, res.output
    assert ResidualCheckpoint.load(ckpt).iteration == 4
    res = runner.invoke(main, ["train", "imitator", "--motions", str(lib), "--out", str(ckpt), "--residual", "0.2"])
    assert res.exit_code == 2 and "only for --kind residual" in res.output
    res = runner.invoke(
        main, ["eval", "imitator", "--motions", str(lib), "--imitator", f"residual:{ckpt}", "--workers", "1", "--quiet"]
    )
    assert res.exit_code == 0, res.output
    assert "residual over tracking, residual bound 0.1" in res.output and "G-MPJPE" in res.output


# ------------------------------------------------------------------ as the methods' teacher
TINY_PPO = replace(RESIDUAL_PPO, iterations=2, num_envs=2, workers=0, steps_per_env=4, epochs=1, minibatch=8)


@pytest.fixture(scope="module")
def teacher_file(tmp_path_factory):
    """A residual imitator's checkpoint after two PPO iterations (the trainer's own file)."""
    clips = {"walk": generate_clip("walk", seed=0, duration=1.0)}
    trained = ResidualTrainer(clips, ResidualTraining(TINY_PPO, critic_warmup=1), ResidualConfig(hidden=(16,))).train()
    assert trained.iteration == 2
    return trained.save(tmp_path_factory.mktemp("teacher") / "residual.pt")


def test_spec_describes_the_kind_its_checkpoint_holds(teacher_file, tmp_path):
    """Tables name a residual checkpoint residual, whatever kind the spec was given."""
    cfg = PolicyConfig(hidden=(8,))
    ppo = Checkpoint(cfg, ActorCritic(cfg)).save(tmp_path / "ppo.pt")
    residual = f"residual over tracking, residual bound 0.2 x body weight ({teacher_file})"
    assert ImitatorSpec("residual", 0.2, str(teacher_file)).describe() == residual
    assert ImitatorSpec.named(f"residual:{teacher_file}", 0.2).describe() == residual
    assert ImitatorSpec("ppo", 0.2, str(teacher_file)).describe() == residual  # the file's method field decides
    assert ImitatorSpec("ppo", 0.2, str(ppo)).describe() == f"ppo ({ppo}), no residual force"
    assert ImitatorSpec.named("tracking", 0.2).describe().startswith("tracking (inverse dynamics), residual bound 0.2")


def _one_line_error(args: list[str]) -> str:
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    return lines[0]


@pytest.mark.parametrize("method", ["simxr", "kinpoly-v"])
def test_distillation_commands_take_a_residual_teacher(method, teacher_file, quest_dir, tmp_path, monkeypatch):
    """``--teacher residual:PATH`` (here a relative path) trains SimXR and KinPoly-v; the run
    keeps the path absolute; bad names and files are one line, exit 2."""
    monkeypatch.chdir(teacher_file.parent)
    run = tmp_path / "run"
    base = ["train", method, "--dataset", str(quest_dir), "--out", str(run)]
    small = ["--backbone", "small", "--no-vision", "--epochs", "1", "--envs", "2", "--horizon", "4"]
    small += ["--minibatch", "8", "--eval-every", "0", "--workers", "0", "--quiet"]
    res = CliRunner().invoke(main, [*base, "--teacher", f"residual:{teacher_file.name}", *small])
    assert res.exit_code == 0, res.output
    named = f"residual:{teacher_file.resolve()}"
    assert f"teacher {named} (residual bound 0.3)" in res.output
    ckpt = load_checkpoint(run)
    assert ckpt.epoch == 1 and ckpt.train_config["teacher"] == named
    if method == "kinpoly-v":  # its evaluation tracks with the same teacher
        assert ckpt.config["teacher"] == named
    forms = "give tracking, ppo:PATH or residual:PATH"
    assert (
        _one_line_error([*base, "--teacher", "residul:x.pt"])
        == f"error: --teacher: 'residul:x.pt' is not a teacher; {forms}"
    )
    assert "'residual' needs its checkpoint" in _one_line_error([*base, "--teacher", "residual"])
    assert "'tracking:x.pt' takes no checkpoint" in _one_line_error([*base, "--teacher", "tracking:x.pt"])
    missing = teacher_file.parent.resolve() / "missing.pt"
    assert _one_line_error([*base, "--teacher", "residual:missing.pt"]).startswith(
        f"error: {missing}: checkpoint not found"
    )
    assert "holds a 'residual' model, not 'ppo'" in _one_line_error([*base, "--teacher", f"ppo:{teacher_file}"])


def test_the_shipped_checkpoint_tracks_two_cmu_clips_at_least_as_well_as_the_controller(cmu_dir, tmp_path):
    """residual:shipped (docs/simulation.md) on two CMU clips of its library's test split, never
    trained on: both succeed under both imitators at bound 0.1, and the shipped one is closer
    (measured: 14.0 against 38.7 mm on 02_02, 39.3 against 54.2 on 08_04)."""
    from simxr_bench.rollout.imitator import rollout
    from simxr_data.library import MotionLibrary

    lib = tmp_path / "cmu"
    import_motions("bvh", lib, [cmu_dir / "02_02.bvh", cmu_dir / "08_04.bvh"], progress=False)
    env = HumanoidEnv()
    shipped = make_teacher("residual:shipped", env.humanoid, residual_bound=0.1)
    assert isinstance(shipped, ResidualImitator) and shipped.checkpoint.samples > 1_000_000
    tracking = make_teacher("tracking", env.humanoid, residual_bound=0.1)
    pieces = [(n, c) for n, c in MotionLibrary(lib).clips() if n.endswith("_000")]
    assert len(pieces) == 2
    for name, clip in pieces:
        ref = env.reference_for(clip, name)
        learned, controller = rollout(env, shipped, ref)[1], rollout(env, tracking, ref)[1]
        assert learned.simxr_success and controller.simxr_success, name
        assert learned.errors.g_mpjpe.mean() <= controller.errors.g_mpjpe.mean(), name
    with pytest.raises(ValueError, match="only residual:shipped"):
        make_teacher("ppo:shipped")
