"""`sglab devices check`: every device opened, read once, vented; failures named."""

from __future__ import annotations

import sys

from softgrip_lab.rig.devcheck import check_devices
from softgrip_lab.rig.rigfile import DriverSpec, load_rig_text
from softgrip_lab.testing.franky_standin import make_franky


def test_the_simulated_rig_checks_out() -> None:
    checks = check_devices(load_rig_text("name: sim\n", "sim.yaml"))
    assert [c.role for c in checks] == ["bending", "loadcell", "arm", "valves"]  # valves last
    assert all(c.ok for c in checks)
    assert checks[-1].detail == "vented" and checks[0].detail.startswith("F1 ")


def test_unknown_and_unavailable_drivers_are_reported_not_raised() -> None:
    # A rig file refuses an unknown driver (test_bad_input.py); a rig built in code is checked
    rig = load_rig_text("devices:\n  arm: {driver: franky}\n", "r.yaml")
    devices = rig.devices.model_copy(update={"valves": DriverSpec(driver="boardd")})
    rig = rig.model_copy(update={"devices": devices})
    by_role = {c.role: c for c in check_devices(rig)}
    assert not by_role["valves"].ok and "unknown driver 'boardd'" in by_role["valves"].detail
    assert not by_role["arm"].ok and "missing 'host'" in by_role["arm"].detail
    assert by_role["bending"].ok


def test_a_franky_arm_is_opened_and_read_on_the_standin(monkeypatch) -> None:
    fr = make_franky()
    monkeypatch.setitem(sys.modules, "franky", fr)
    rig = load_rig_text("devices:\n  arm: {driver: franky, host: 172.16.0.2}\n", "r.yaml")
    arm = {c.role: c for c in check_devices(rig)}["arm"]
    assert arm.ok and arm.detail == "at (0.0, 0.0, 0.0) mm"
    assert [r.fci_hostname for r in fr.standin.robots] == ["172.16.0.2"]
    assert not fr.standin.robots[0].is_in_control
    fr.standin.connect_error = "libfranka: Connection timeout"
    arm = {c.role: c for c in check_devices(rig)}["arm"]
    assert not arm.ok and arm.detail == (
        "franka at 172.16.0.2: cannot connect: libfranka: Connection timeout"
    )


def test_cli_exit_code_and_table(tmp_path, sglab, repo) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("devices:\n  arm: {driver: franky, host: 127.0.0.1}\n")
    result = sglab("devices", "check", "--rig", str(bad), cwd=tmp_path)
    assert result.returncode == 1
    assert "FAILED" in result.stdout and "softgrip-lab[franka]" in result.stdout
    ok = sglab(
        "devices", "check", "--rig", str(repo / "protocols" / "rigs" / "sim.yaml"), cwd=tmp_path
    )
    assert ok.returncode == 0 and ok.stdout.count(" ok ") == 4
