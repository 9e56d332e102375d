"""Issue 21's random boxes: the URDF a BoxCase writes is read back by load_spec with its truth."""
import pytest

from scenes.objects import load_spec
from scenes.random_objects import ISSUE21, BoxCase


@pytest.mark.parametrize("case", ISSUE21, ids=lambda c: c.name)
def test_a_written_box_reads_back_with_its_parameters(case, tmp_path):
    path = tmp_path / f"{case.name}.urdf"
    path.write_text(case.urdf())
    spec = load_spec(str(path))
    for k, v in (("m", case.m), ("x_c", case.x_c), ("z_c", case.z_c), ("mu_t", case.mu_t), ("width", case.W),
                 ("top_height", case.H)):
        assert spec.truth()[k] == pytest.approx(v, abs=1e-6), k


def test_a_com_outside_the_box_is_refused():
    with pytest.raises(ValueError, match="outside the box"):
        BoxCase("bad", 0.1, 0.1, 0.1, 1.0, 0.12, 0.05, 0.3, (0.45, 0.0, 0.0), 0).urdf()
