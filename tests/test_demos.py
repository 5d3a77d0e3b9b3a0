import numpy as np
import pytest

from occtrl.data import Demo, Demos
from occtrl.exceptions import DataFileError, InputError


def make(n=3, D=2):
    rng = np.random.default_rng(1)
    return Demos([Demo(np.linspace(0, 1 + i, 20 + 5 * i), rng.normal(size=(20 + 5 * i, D))) for i in range(n)])


def test_list_like():
    d = make(4)
    assert len(d) == 4 and d.D == 2
    assert isinstance(d[1], Demo) and len(d[1:3]) == 2 and len(d[[0, 3]]) == 2
    assert [x.T for x in d] == [20, 25, 30, 35]


def test_resample_and_features_shapes():
    d = make(3)
    r = d.resample(50)
    assert all(x.T == 50 for x in r)
    f = d.features(order=2, time=True)
    assert [a.shape for a in f] == [(20, 7), (25, 7), (30, 7)]
    assert d.stacked().shape == (75, 2)


def test_npz_and_csv_round_trip(tmp_path):
    d = make(3)
    d.save(tmp_path / "d.npz")
    e = Demos.load(tmp_path / "d.npz")
    for a, b in zip(d, e):
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.x, b.x)
    paths = d.to_csv(tmp_path / "csv")
    f = Demos.from_folder(tmp_path / "csv")
    assert f.names == d.names and len(f) == 3
    for a, b in zip(d, f):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.t, b.t)
    g = Demos.from_csv(paths[1])
    np.testing.assert_array_equal(g[0].x, d[1].x)


def test_given_derivatives_survive_npz(tmp_path):
    t = np.linspace(0, 1, 10)
    d = Demos([Demo(t, t[:, None] ** 2, {1: 2 * t[:, None]})])
    d.save(tmp_path / "g.npz")
    np.testing.assert_array_equal(Demos.load(tmp_path / "g.npz")[0].derivative(1), 2 * t[:, None])


def test_errors():
    with pytest.raises(InputError, match="no demonstration"):
        Demos([])
    t = np.linspace(0, 1, 5)
    with pytest.raises(InputError, match=r"demo 1 has shape \(5, 3\).*demo 0 has shape \(5, 2\)"):
        Demos([Demo(t, np.zeros((5, 2))), Demo(t, np.zeros((5, 3)))])
    with pytest.raises(InputError, match="demo 1: non-finite"):
        Demos([(t, np.zeros(5)), (t, np.array([0, 1, np.nan, 0, 0.0]))])


def test_csv_errors(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(DataFileError, match="no time column"):
        Demos.from_csv(p)
    with pytest.raises(DataFileError, match="cannot read"):
        Demos.from_csv(tmp_path / "missing.csv")
    with pytest.raises(DataFileError, match="not a folder"):
        Demos.from_folder(tmp_path / "nope")


def test_load_of_corrupt_or_foreign_files_names_the_file(tmp_path):
    (tmp_path / "corrupt.npz").write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(DataFileError, match="corrupt.npz"):
        Demos.load(tmp_path / "corrupt.npz")
    np.savez(tmp_path / "nokey.npz", a=np.zeros(2))
    with pytest.raises(DataFileError, match="nokey.npz: not saved Demos"):
        Demos.load(tmp_path / "nokey.npz")
    np.savez(tmp_path / "short.npz", n=np.array(2), names=np.array(["x"]), t_0=np.arange(3.0), x_0=np.zeros((3, 1)))
    with pytest.raises(DataFileError, match="short.npz: demo 1 of 2 is missing"):
        Demos.load(tmp_path / "short.npz")
    np.savez(tmp_path / "nan.npz", n=np.array(1), names=np.array(["x"]), t_0=np.array([0.0, 1.0, 1.0]), x_0=np.zeros((3, 1)))
    with pytest.raises(DataFileError, match="nan.npz: demo 0: time stamps not increasing"):
        Demos.load(tmp_path / "nan.npz")
    with pytest.raises(DataFileError, match="absent.npz"):
        Demos.load(tmp_path / "absent.npz")


def test_not_an_iterable_is_named():
    # issue 15 (catalogue): Demos(None) gave "'NoneType' object is not iterable"
    for bad in (None, 3.0, "abc"):
        with pytest.raises(InputError, match="Demos"):
            Demos(bad)


def test_from_csv_of_no_path_is_named():
    # issue 15 (catalogue): from_csv(None) / (3) gave "'NoneType' object is not iterable"
    for bad in (None, 3, []):
        with pytest.raises(InputError, match="from_csv: paths"):
            Demos.from_csv(bad)
