"""fit_with_corpus: the embedded heads fitted on synthesized clips plus one or more corpora's fit split."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.audiosynth.labelled import SynthSpec, synthesize
from acousticdiffusion.recognizer.fit.corpus_fit import CorpusFitConfig, fit_with_corpus
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks

SLICE = Path(__file__).resolve().parents[2] / "data" / "odas_corpus"


@pytest.fixture(scope="module")
def clips() -> list:
    return synthesize(SynthSpec(distress=3, calm=3, per_nonspeech=1, seed=5))


def test_fit_reads_the_fit_split_of_every_corpus(clips: list, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(SLICE, copy)
    n_fit = len(corpus_tracks(SLICE, "fit"))
    assert n_fit > 0
    one = fit_with_corpus(clips, SLICE, cfg=CorpusFitConfig(batch=8))
    two = fit_with_corpus(clips, [SLICE, copy], cfg=CorpusFitConfig(batch=8))
    r1, r2 = one.fit_report, two.fit_report
    assert r1["corpus"] == [str(SLICE)] and r2["corpus"] == [str(SLICE), str(copy)]
    assert r1["corpus_fit_tracks"] == n_fit and r2["corpus_fit_tracks"] == 2 * n_fit
    assert r2["corpus_fit_decisions"] == 2 * r1["corpus_fit_decisions"] > 0
    assert r2["corpus_fit_speech_decisions"] == 2 * r1["corpus_fit_speech_decisions"]
    # the latent standardization comes from the synthesized clips only: the corpora do not move it
    assert np.array_equal(one.tensors["latent_mean"], two.tensors["latent_mean"])
    w = two.tensors["track_speech_w"]
    assert w.shape == (135,) and np.all(np.isfinite(w))


def test_a_folder_without_a_manifest_is_named(clips: list, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"empty.*manifest\.json"):
        fit_with_corpus(clips, [SLICE, tmp_path / "empty"])
    with pytest.raises(ValueError, match="no corpus"):
        fit_with_corpus(clips, [])
