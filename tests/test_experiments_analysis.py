"""experiments.analysis: argument checks of analyze_configuration."""

from __future__ import annotations

import pytest

from drake_singular.experiments.analysis import analyze_configuration, parse_q


def test_analyze_configuration_value_errors():
    with pytest.raises(ValueError, match=r"q\[1\] = None is not a number"):
        parse_q("puma560", [0, None, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="has 3 joints"):
        analyze_configuration("planar_3r", [0.0, 1.0])
    result = analyze_configuration("planar_3r", [0.3, 1.0, -0.6])
    assert result["rank"] == 3 and result["characteristic_length_m"] == pytest.approx(1.5)
