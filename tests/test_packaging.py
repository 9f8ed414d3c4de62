"""Every subpackage of the source tree is listed in pyproject.toml, so a wheel holds it all.

(A subpackage missing from `[tool.setuptools] packages` installs without complaint and fails
only when imported: the restructured `experiments.bench` once did.)
"""

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_packaged():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    in_tree = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "drake_singular").rglob("__init__.py")
    }
    assert in_tree - listed == set(), "add these to [tool.setuptools] packages"
    # Besides the models, the listed packages without __init__.py hold only data (YAML).
    for name in listed - in_tree - {"drake_singular.models"}:
        where = ROOT.joinpath(*name.split("."))
        assert where.name == "data" and list(where.glob("*.yaml")), name
    assert config["package-dir"]["drake_singular.models"] == "models"


def test_package_data_globs_match_files():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]
    for package, globs in data.items():
        where = (
            ROOT / "models"
            if package == "drake_singular.models"
            else ROOT.joinpath(*package.split("."))
        )
        for pattern in globs:
            assert list(where.glob(pattern)), f"{package}: {pattern} matches no file in {where}"
