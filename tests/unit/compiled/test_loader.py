"""The core is optional: a missing core is one warning per purpose, never an error."""

from __future__ import annotations

import warnings

import pytest

from wbc.compiled import loader


def test_missing_core_warns_once_per_purpose(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(loader, "_cache", {loader.CORE_MODULE: None})
    monkeypatch.setattr(loader, "_warned", set())
    with pytest.warns(loader.CoreMissingWarning, match="Python reference"):
        assert loader.require_core("a test") is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert loader.require_core("a test") is None  # the second time: silent
        assert not loader.core_available()


def test_an_unimportable_core_is_none(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(loader, "_cache", {})
    monkeypatch.setattr(loader, "CORE_MODULE", "_wbc_core_that_does_not_exist")
    assert loader.load_core() is None
