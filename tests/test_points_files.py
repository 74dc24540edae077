"""Points files: one reader (ompl_field.points_files) for a tour's targets and a campaign's
points, so the same file reads the same way in both."""

from __future__ import annotations

import pytest

import ompl_field as of
from ompl_field.benchmark.campaign.pairs import read_points
from ompl_field.points_files import read_points_crs
from ompl_field.tours import read_targets_crs


class _Where:
    """What the campaign's config checker passes: ``error(keys, message)`` -> an exception."""

    def error(self, keys, message):
        return of.FieldError(f"{'.'.join(keys)}: {message}")


def test_a_spreadsheet_csv_reads_the_same_as_targets_and_as_campaign_points(tmp_path):
    # Windows-1252, semicolons and decimal commas (a spreadsheet in many locales), a comment line
    path = tmp_path / "pts.csv"
    path.write_bytes("# survey points, caf\xe9 corner\nname;x;y\np0;105,5;220\np1;255;285,25\n".encode("cp1252"))
    targets, crs = read_targets_crs(path)
    assert targets == {"p0": (105.5, 220.0), "p1": (255.0, 285.25)} and crs is None
    points, pcrs = read_points(_Where(), ("problems", "grid"), path)
    assert points == list(targets.items()) and pcrs is None


def test_header_is_optional_for_campaign_points_only(tmp_path):
    path = tmp_path / "pts.csv"
    path.write_text("p0,1,2\np1,3,4\n")
    assert read_points(_Where(), ("problems", "grid"), path)[0] == [("p0", (1.0, 2.0)), ("p1", (3.0, 4.0))]
    with pytest.raises(of.TourError, match="expected a CSV header 'name,x,y', got 'p0,1,2'"):
        read_targets_crs(path)
    path.write_text("name,x,y\np0,1,2\np0,3,4\n")
    with pytest.raises(of.FieldError, match="line 3: duplicate point name 'p0'"):
        read_points(_Where(), ("problems", "grid"), path)
    with pytest.raises(of.TourError, match="line 3: duplicate target name 'p0'"):
        read_points_crs(path)
    path.write_text("name,x,y\nno good,1,2\n")  # a campaign's names name its problems
    with pytest.raises(of.FieldError, match="point name 'no good' may use letters"):
        read_points(_Where(), ("problems", "grid"), path)
