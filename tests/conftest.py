"""The two configurations of the suite: with the native kernel, and without it (``MMPC_NATIVE=0``).

A run with the kernel records which tests called it (in this process: :func:`mmpc.native.library` returned
it) in pytest's cache; a later run with ``-m native`` selects those tests, and those of the modules that run
mmpc in subprocesses (NATIVE_MODULES), for ``MMPC_NATIVE=0 pytest -m native``, which ``make test`` runs second:
the tests whose code path differs without the kernel. With nothing recorded yet, every test is selected.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mmpc.native import loader

#: Modules whose tests run mmpc in a subprocess (the kernel's use there is not seen from here).
NATIVE_MODULES = {"test_cli.py", "test_examples.py", "test_readme_commands.py", "test_errors_doc.py", "test_html.py"}
CACHE_KEY = "mmpc/native_tests"

_used: set[str] = set()
_current: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "native: its code path differs without the kernel (MMPC_NATIVE=0 run)")
    real = loader.library

    def library():  # type: ignore[no-untyped-def]
        lib = real()
        if lib is not None and _current:
            _used.add(_current[0])
        return lib

    loader.library = library  # type: ignore[assignment]  # the copies (mmpc.native.copy) call it through the module


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    cache = getattr(config, "cache", None)
    recorded = cache.get(CACHE_KEY, None) if cache is not None else None
    for item in items:
        if recorded is None or item.nodeid in recorded or item.path.name in NATIVE_MODULES:
            item.add_marker(pytest.mark.native)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):  # type: ignore[no-untyped-def]
    _current[:] = [item.nodeid]
    yield
    _current.clear()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    # only a whole run with the kernel records (the suite's own paths, no -m or -k), adding to what was there
    config = session.config
    whole = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    whole = whole and not config.option.markexpr and not config.option.keyword
    cache = getattr(config, "cache", None)
    if loader.enabled() and whole and _used and cache is not None:
        cache.set(CACHE_KEY, sorted(_used | set(cache.get(CACHE_KEY, []))))


#: The keys that shape thesis_mmr_6dof_safe.toml's references to its support (the base's ruckig profile, the arm
#: phase's trajectory); without them it is the thesis's line at constant speed and the set-point arm swing.
SUPPORT_SHAPING = {"reference": 'reference = "line"', "v_max": None, "j_max": None, "support_margin": None}


def unshaped_safe_text() -> str:
    """controllers/thesis_mmr_6dof_safe.toml with the thesis's unshaped references (``reference = "line"``, no
    ``v_max``, ``j_max``, ``support_margin``), its URDF paths made absolute: for the tests of the set-point swing
    and the whole-body mode, which the support shaping replaces or refuses."""
    specs = Path(__file__).resolve().parents[1] / "controllers"
    text = (specs / "thesis_mmr_6dof_safe.toml").read_text().replace('"../urdf/', f'"{specs.parent / "urdf"}/')
    out, found = [], set()
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key in SUPPORT_SHAPING:
            found.add(key)
            if SUPPORT_SHAPING[key] is not None:
                out.append(SUPPORT_SHAPING[key])
            continue
        out.append(line)
    missing = set(SUPPORT_SHAPING) - found
    assert not missing, f"thesis_mmr_6dof_safe.toml no longer has the keys {missing}"
    return "\n".join(out) + "\n"


@pytest.fixture(scope="session")
def safe_line(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The path of :func:`unshaped_safe_text` written to a temporary directory."""
    path = tmp_path_factory.mktemp("safe_line") / "thesis_mmr_6dof_safe_line.toml"
    path.write_text(unshaped_safe_text())
    return path


@pytest.fixture
def turntable(tmp_path: Path):  # type: ignore[no-untyped-def]
    """A one-joint turntable (a 2 kg point 0.5 m from the axis: I = 0.5 kg m²; |τ| ≤ 5 N m, i.e. 10 rad/s² of
    deceleration at the torque limit; |v| ≤ 4 rad/s; q in [-10, 1] rad), for fl-cmpc's viability rows."""
    from mmpc.robot import load_robot

    path = tmp_path / "turntable.urdf"
    path.write_text(
        '<robot name="t"><link name="base"/><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-10" upper="1" effort="5" velocity="4"/></joint><link name="arm">'
        '<inertial><origin xyz="0.5 0 0"/><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link></robot>"
    )
    return load_robot(str(path), load_visuals=False)
