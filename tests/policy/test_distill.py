"""The one-step sampler: parsing, sampling, distillation (targets, training, resume) and attaching."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from acousticdiffusion.errors import PolicyMismatchError
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.onnx_runtime import ONESTEP_FILE, OnnxPolicy
from acousticdiffusion.policy.sampler import SamplerSpec, sample_candidates, sample_paths
from acousticdiffusion.policy.training.distill import (
    DistillConfig,
    attach_student,
    distill,
    fingerprint,
    load_teacher,
    make_targets,
    teacher_draws,
)
from acousticdiffusion.policy.training.export import export_onnx
from acousticdiffusion.policy.training.network import PolicyNet
from acousticdiffusion.policy.training.torch_backend import TorchBackend
from acousticdiffusion.tomlconfig import ConfigError
from policy_helpers import SMALL, random_split

TINY = DistillConfig(hidden=(32, 32), basis=80, draws=2, teacher_steps=4, chunk_windows=16, steps=200, batch_size=32, lr=3e-3,
                     ckpt_every=50, val_every=100, warmup_steps=5, threads=1)


@pytest.fixture(scope="module")
def teacher(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("teacher")
    torch.manual_seed(0)
    net = PolicyNet(SMALL).eval()
    data = random_split(SMALL, 40, seed=1)
    stats = Stats.fit(data)
    export_onnx(net, stats.to_dict(), folder, {"recognizer_backend": "embedded", "layout_version": "test", "step": 7})
    return folder, data


def test_sampler_names_parse_and_bad_ones_name_the_key() -> None:
    assert SamplerSpec.parse("ddim16") == SamplerSpec("ddim16", 16)
    assert SamplerSpec.parse("onestep").onestep and SamplerSpec.parse("onestep").steps == 1
    assert not SamplerSpec.parse("ddim4").onestep
    for bad in ("ddim", "ddim0", "ddim101", "one-step", 16, None, "DDIM16"):
        with pytest.raises(ValueError, match=r"`\[runtime\] sampler` = "):
            SamplerSpec.parse(bad, "[runtime] sampler")


def test_the_runtime_config_rejects_an_unknown_sampler() -> None:
    from acousticdiffusion.runtime.config import LoopConfig

    assert LoopConfig().sampler == "onestep"
    with pytest.raises(ConfigError, match=r"sampler.*'ddim-16'"):
        LoopConfig(sampler="ddim-16")


class _Student:
    """A backend whose one-step student returns 2x the noise (so clipping shows) and records its calls."""

    def __init__(self) -> None:
        self.calls: list[int] = []

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        return np.zeros((bev.shape[0], SMALL.cond_dim), np.float32), np.ones((bev.shape[0], 2), np.float32)

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        raise AssertionError("the one-step sampler must not call the denoiser")

    def onestep(self, sample, cond):  # type: ignore[no-untyped-def]
        self.calls.append(sample.shape[0])
        assert cond.shape == (sample.shape[0], SMALL.cond_dim)
        return 2.0 * sample


def test_onestep_paths_are_the_clipped_student_output_of_the_same_noise() -> None:
    data = random_split(SMALL, 5)
    stats = Stats.fit(data)
    b = _Student()
    paths, src = sample_paths(b, SMALL, stats, data["bev"], data["doa"], data["ego"], data["latent"],
                              np.random.default_rng(3), sampler=SamplerSpec.parse("onestep"))
    noise = np.random.default_rng(3).standard_normal((5, SMALL.horizon, SMALL.action_dim)).astype(np.float32)
    np.testing.assert_allclose(paths, stats.traj.unnormalize(np.clip(2.0 * noise, -1, 1)), rtol=1e-6)
    assert b.calls == [5] and src.shape == (5, 2)


def test_onestep_candidates_are_one_batched_call_and_refuse_warm_start() -> None:
    data = random_split(SMALL, 1)
    stats = Stats.fit(random_split(SMALL, 8))
    b = _Student()
    one = SamplerSpec.parse("onestep")
    args = (b, SMALL, stats, data["bev"], data["doa"], data["ego"], data["latent"], 6)
    paths, src = sample_candidates(*args, np.random.default_rng(0), sampler=one)
    assert paths.shape == (6, SMALL.horizon, 2) and b.calls == [6] and src.shape == (2,)
    assert np.ptp(paths[:, -1, 0]) > 0  # each candidate from its own noise
    with pytest.raises(ValueError, match="warm start"):
        sample_candidates(*args, np.random.default_rng(0), warm=paths[0], sampler=one)
    with pytest.raises(ValueError, match="inpainting"):
        sample_candidates(*args, np.random.default_rng(0), prefix=paths[0, :5], sampler=one)
    with pytest.raises(ValueError, match="no one-step student"):
        sample_candidates(TorchBackend(PolicyNet(SMALL)), *args[1:], np.random.default_rng(0), sampler=one)


def test_a_policy_without_a_student_names_its_samplers(teacher) -> None:  # type: ignore[no-untyped-def]
    folder, _ = teacher
    with pytest.raises(PolicyMismatchError, match=r"no one-step student.*\['ddim16'\]"):
        OnnxPolicy(folder, threads=1, sampler="onestep")
    assert OnnxPolicy(folder, threads=1, sampler="ddim8").sampler == SamplerSpec("ddim8", 8)


def test_teacher_draws_are_what_the_ddim_sampler_draws(teacher) -> None:  # type: ignore[no-untyped-def]
    folder, data = teacher
    net, cfg, stats, _ = load_teacher(folder)
    idx = np.arange(3)
    rng = np.random.default_rng(5)
    paths, _ = sample_paths(TorchBackend(net), cfg, stats, data["bev"][idx], data["doa"][idx], data["ego"][idx],
                            data["latent"][idx], rng, sampler=SamplerSpec.ddim(4))
    noise = np.random.default_rng(5).standard_normal((3, 1, cfg.horizon, cfg.action_dim)).astype(np.float32)
    cond, x0 = teacher_draws(net, cfg, stats, data, idx, noise, 4)
    np.testing.assert_allclose(stats.traj.unnormalize(x0[:, 0]), paths, atol=1e-4)
    assert cond.shape == (3, cfg.cond_dim) and np.abs(x0).max() <= 1.0


def test_teacher_draws_resume_from_their_chunks(teacher, tmp_path) -> None:  # type: ignore[no-untyped-def]
    folder, data = teacher
    net, cfg, stats, _ = load_teacher(folder)
    first = make_targets(net, cfg, stats, data, tmp_path, 2, 4, 0, 16, progress=False)
    files = sorted(tmp_path.glob("chunk-*.npz"))
    assert len(files) == 3 and first["target"].shape == (40, 2, cfg.horizon, cfg.action_dim)
    stamp = {f: f.stat().st_mtime_ns for f in files}
    files[1].unlink()  # as if killed while drawing chunk 1
    again = make_targets(net, cfg, stats, data, tmp_path, 2, 4, 0, 16, progress=False)
    assert files[0].stat().st_mtime_ns == stamp[files[0]] and files[2].stat().st_mtime_ns == stamp[files[2]]
    for k in ("cond", "noise", "target"):
        np.testing.assert_array_equal(first[k], again[k])
    other = make_targets(net, cfg, stats, data, tmp_path, 2, 4, 1, 16, progress=False)  # another seed: redrawn
    assert not np.array_equal(other["noise"], first["noise"])


def test_the_student_learns_the_teacher_and_resumes_bit_for_bit(teacher, tmp_path) -> None:  # type: ignore[no-untyped-def]
    folder, data = teacher
    full = distill(data, data, folder, tmp_path / "a", TINY, progress=False)
    hist = full.history
    assert [h["step"] for h in hist] == [1, 100, 200]
    assert hist[-1]["loss"] < 0.6 * hist[0]["loss"]  # it fits the teacher's draws (a random teacher: no generalization to expect)
    assert {"val_mse_vs_teacher", "val_bearing_err_deg_student", "val_bearing_err_deg_teacher"} <= set(hist[-1])
    part = distill(data, data, folder, tmp_path / "b", TINY, stop_after=100, progress=False)
    assert part.step == 100
    done = distill(data, data, folder, tmp_path / "b", TINY, progress=False)
    from safetensors.torch import load_file

    a, b = load_file(str(full.checkpoint / "ema.safetensors")), load_file(str(done.checkpoint / "ema.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert done.history == full.history
    with pytest.raises(ValueError, match="another distill"):
        distill(data, data, folder, tmp_path / "b", dataclasses.replace(TINY, hidden=(16,)), progress=False)


def test_attaching_the_student_makes_the_onestep_sampler_loadable(teacher, tmp_path) -> None:  # type: ignore[no-untyped-def]
    folder, data = teacher
    run = distill(data, None, folder, tmp_path / "run", dataclasses.replace(TINY, steps=10, ckpt_every=10), progress=False)
    import shutil

    into = tmp_path / "model"
    shutil.copytree(folder, into)
    entry = attach_student(tmp_path / "run", into)
    assert entry["parity_max_abs"] < 1e-5 and entry["teacher_sampler"] == "ddim4" and run.step == 10
    meta = json.loads((into / "policy.json").read_text())
    assert meta["samplers"]["onestep"]["file"] == ONESTEP_FILE and (into / ONESTEP_FILE).exists()
    pol = OnnxPolicy(into, threads=1, sampler="onestep")
    assert sorted(pol.samplers()) == ["ddim16", "onestep"]
    paths, _ = sample_candidates(pol, pol.cfg, pol.stats, data["bev"][:1], data["doa"][:1], data["ego"][:1],
                                 data["latent"][:1], 4, np.random.default_rng(0), sampler=pol.sampler)
    assert paths.shape == (4, SMALL.horizon, 2) and np.isfinite(paths).all()
    # the same folder with the teacher's DDIM shares the graphs' sessions and draws as a fresh load does
    ddim = pol.with_sampler(None)
    assert ddim.encoder is pol.encoder and ddim.denoiser is pol.denoiser and ddim.student is None
    assert ddim.sampler.name == "ddim16" and pol.sampler.onestep  # the original keeps its sampler
    fresh = OnnxPolicy(into, threads=1)
    args = (data["bev"][:1], data["doa"][:1], data["ego"][:1], data["latent"][:1], 3)
    a, _ = sample_candidates(ddim, ddim.cfg, ddim.stats, *args, np.random.default_rng(1), sampler=ddim.sampler)
    b, _ = sample_candidates(fresh, fresh.cfg, fresh.stats, *args, np.random.default_rng(1), sampler=fresh.sampler)
    np.testing.assert_array_equal(a, b)
    back = ddim.with_sampler("onestep")
    assert back.student is not None and back.encoder is pol.encoder
    with pytest.raises(PolicyMismatchError, match="no one-step student"):
        OnnxPolicy(folder, threads=1).with_sampler("onestep")  # the teacher folder has none attached
    # another teacher (other graphs) refuses the student
    other = tmp_path / "other"
    torch.manual_seed(1)
    export_onnx(PolicyNet(SMALL).eval(), json.loads((folder / "policy.json").read_text())["stats"], other,
                {"recognizer_backend": "embedded", "layout_version": "test"})
    assert fingerprint(other) != fingerprint(folder)
    with pytest.raises(ValueError, match="not the teacher"):
        attach_student(tmp_path / "run", other)


def test_the_student_draws_smooth_paths_in_its_cosine_basis() -> None:
    from acousticdiffusion.metrics import roughness
    from acousticdiffusion.policy.training.student import OneStepStudent, cosine_basis

    b = cosine_basis(80, 16)
    np.testing.assert_allclose((b @ b.T).numpy(), np.diag([80.0] + [40.0] * 15), atol=1e-3)  # orthogonal rows
    torch.manual_seed(0)
    st = OneStepStudent(80, 2, 8, (16,), basis=16).eval()
    with torch.no_grad():
        x = st(torch.randn(5, 80, 2), torch.randn(5, 8)).numpy()
    coef = np.linalg.lstsq(b.numpy().T, x.transpose(1, 0, 2).reshape(80, -1), rcond=None)
    assert coef[1].max() < 1e-8  # every output lies in the span of the 16 terms
    noise = np.random.default_rng(0).standard_normal((5, 80, 2))
    assert roughness(x).mean() < 0.05 * roughness(noise * np.abs(x).mean()).mean()
    with pytest.raises(ValueError, match="`basis` = 0"):
        OneStepStudent(80, 2, 8, (16,), basis=0)


def test_distill_config_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"`draws` = 0"):
        DistillConfig(draws=0)
    with pytest.raises(ConfigError, match=r"`hidden` = \[\]"):
        DistillConfig(hidden=())
    with pytest.raises(ConfigError, match=r"`lr` = -1"):
        DistillConfig(lr=-1)
    with pytest.raises(ConfigError, match=r"`basis` = 81"):
        DistillConfig(basis=81)
    assert DistillConfig.from_dict(DistillConfig().to_dict()) == DistillConfig()
