"""`footteleop energy --out DIR` writes the two PNGs; bad --device is a one-line error."""

from footteleop.cli import main


def test_energy_command_writes_pngs(tmp_path, capsys):
    assert main(["energy", "--out", str(tmp_path / "e")]) == 0
    for name in ("energy_phi.png", "energy_xy.png"):
        p = tmp_path / "e" / name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_energy_command_bad_device(tmp_path, capsys):
    assert main(["energy", "--out", str(tmp_path), "--device", "nope.toml"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("footteleop: error:") and "nope.toml" in err and "\n" not in err
