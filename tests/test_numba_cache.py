"""An edit of a file that compiled code calls into invalidates the caller's numba cache."""
import os

from bipedlab import numba_cache


def test_track_dependencies_touches_the_module_only_when_a_dependency_changes(tmp_path, monkeypatch):
    monkeypatch.setattr(numba_cache, "PACKAGE", tmp_path)
    module = tmp_path / "engine.py"
    rule = tmp_path / "rules.py"
    module.write_text("x = 1\n")
    rule.write_text("def f(): return 1\n")
    os.utime(module, (1_000_000, 1_000_000))
    numba_cache.track_dependencies(str(module), "rules.py")
    first = module.stat().st_mtime
    assert first != 1_000_000  # first import: no stamp yet, so the cache is refreshed
    os.utime(module, (2_000_000, 2_000_000))
    numba_cache.track_dependencies(str(module), "rules.py")
    assert module.stat().st_mtime == 2_000_000  # nothing changed: numba's cache stays valid
    rule.write_text("def f(): return 2\n")
    numba_cache.track_dependencies(str(module), "rules.py")
    assert module.stat().st_mtime != 2_000_000  # the rule changed: the engine will be recompiled
