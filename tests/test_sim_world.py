"""The PyBullet workcell with real physics (DIRECT mode): motions end inside their windows and follow
window updates, grasps and hand-overs move the balls, the world check sees where they are."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pybullet")

from PIL import Image

from chaski_core.errors import ChaskiError, PlanError
from chaski_core.plan import load_plan, parse_plan, plan_to_dict
from chaski_sim.render import save_gif, snapshot
from chaski_sim.workcell import Workcell
from chaski_sim.world import BIN_HALF, DT

ROOT = Path(__file__).resolve().parent.parent
PLAN = load_plan(ROOT / "plans" / "barrett_two_arm.yaml")
SEQUENCE = [
    ("left", "loc1"),
    ("left", "loc2"),
    ("right", "loc3"),
    ("left", "loc4"),
    ("left", "pick_striped_left"),
    ("right", "pick_striped_right"),
]


def _do(wc: Workcell, agent: str, activity: str, lo_off: float | None = None, hi_off: float | None = None):
    lo, hi = PLAN.activity(activity).options[agent]
    now = wc.time
    wc.start(agent, activity, now + (lo if lo_off is None else lo_off), now + (hi if hi_off is None else hi_off))
    return now, wc.run_until_idle()


def _hand_over(wc: Workcell, give: str, take: str, giver: str, taker: str, lo: float = 5, hi: float = 7):
    now = wc.time
    wc.start(giver, give, now + lo, now + hi)
    wc.start(taker, take, now + lo, now + hi)
    return now, wc.run_until_idle()


def test_a_motion_ends_at_the_earliest_time_its_window_and_pace_allow() -> None:
    wc = Workcell(PLAN)
    try:
        start, [out] = _do(wc, "left", "loc1")
        assert out.success, out.message
        assert start + 8 - 1e-9 <= out.finish <= start + 10 + 1e-9
        assert out.finish == pytest.approx(start + 8, abs=1e-9)  # the plan's fastest for left, exactly
        # the window is later than the pace: the arm slows down to end inside it
        start, [out] = _do(wc, "right", "loc3", 9.3, 9.4)
        assert out.success and start + 9.3 - 1e-9 <= out.finish <= start + 9.4 + 1e-9
        # the ball really moved into the bin of the arm that removed it
        x, y, z = wc.world.ball_position("ball3")
        bx, by = wc.world.layout.arms["right"].bin
        assert abs(x - bx) < BIN_HALF and abs(y - by) < BIN_HALF and z < 0.1
    finally:
        wc.close()


def test_a_window_update_retimes_the_rest_of_the_motion() -> None:
    wc = Workcell(PLAN)
    try:
        now = wc.time
        run = wc.start("left", "loc2", now + 8, now + 10)
        while wc.time < now + 3:
            assert not wc.step()
        assert 0.2 < run.progress < 0.5
        assert wc.update_window("left", "loc2", now + 9.6, now + 9.7)
        assert not wc.update_window("right", "loc2", now + 1, now + 2)  # not running there
        [out] = wc.run_until_idle()
        assert out.success and now + 9.6 - 1e-9 <= out.finish <= now + 9.7 + 1e-9
    finally:
        wc.close()


def test_a_slowed_arm_ends_late_and_says_so() -> None:
    wc = Workcell(PLAN, slow={"left": 1.5})
    try:
        start, [out] = _do(wc, "left", "loc1")
        assert not out.success
        assert out.finish == pytest.approx(start + 12, abs=DT)  # 1.5 x the plan's 8 s
        assert "s after its window" in out.message and "slow x1.5" in out.message
        start, [out] = _do(wc, "left", "pick_striped_left")  # 1.5 x 4 = 6 s fits the window [4, 6]
        assert out.success and out.finish == pytest.approx(start + 6, abs=1e-9)
    finally:
        wc.close()


def test_the_whole_scenario_passes_the_world_check() -> None:
    wc = Workcell(PLAN)
    try:
        for agent, activity in SEQUENCE:
            _, outs = _do(wc, agent, activity)
            assert [o.success for o in outs] == [True], outs
        for give, take, giver, taker in (
            ("give_left", "take_left", "left", "right"),
            ("give_right", "take_right", "right", "left"),
        ):
            start, outs = _hand_over(wc, give, take, giver, taker)
            assert sorted(o.activity for o in outs) == sorted([give, take])
            assert all(o.success and start + 5 - 1e-9 <= o.finish <= start + 7 + 1e-9 for o in outs), outs
        check = wc.world_check()
        assert check["ok"], check["problems"]
        # independent of the check's own code: where each ball lies against the layout
        lay = wc.world.layout
        expected = {
            "ball1": "left",
            "ball2": "left",
            "ball3": "right",
            "ball4": "left",
            "striped_left": "right",
            "striped_right": "left",
        }
        for ball, arm in expected.items():
            x, y, z = wc.world.ball_position(ball)
            bx, by = lay.arms[arm].bin
            assert math.hypot(x - bx, y - by) < 0.15 and z < 0.1, (ball, (x, y, z))
    finally:
        wc.close()


def test_the_world_check_names_what_is_wrong() -> None:
    wc = Workcell(PLAN)
    try:
        _do(wc, "left", "loc1")
        check = wc.world_check()
        assert not check["ok"]
        problems = "\n".join(check["problems"])
        assert "ball1" not in problems
        for ball in ("ball2", "ball3", "ball4"):
            assert f"{ball} is not in a bin" in problems
        assert "striped_left was not handed over" in problems and "striped_right was not handed over" in problems
    finally:
        wc.close()


def test_a_hand_over_without_its_partner_fails_at_the_window_end() -> None:
    wc = Workcell(PLAN)
    try:
        _do(wc, "left", "pick_striped_left")
        now = wc.time
        wc.start("left", "give_left", now + 5, now + 7)
        [out] = wc.run_until_idle()
        assert not out.success and "right was not at the meeting point" in out.message
        assert wc.world.arms["left"].held == "striped_left"  # it kept the ball
    finally:
        wc.close()


def test_a_grasp_of_a_ball_that_is_not_there_fails_cleanly() -> None:
    wc = Workcell(PLAN)
    try:
        _do(wc, "left", "loc1")
        wc.done.clear()  # pretend loc1 was never done: its ball is already in the bin
        _, [out] = _do(wc, "right", "loc1")
        assert not out.success and "right missed ball1" in out.message
    finally:
        wc.close()


def test_bad_requests_and_plans_are_errors_not_tracebacks() -> None:
    wc = Workcell(PLAN)
    try:
        with pytest.raises(ChaskiError, match="left has no option for pick_striped_right"):
            wc.start("left", "pick_striped_right", 1, 2)
        with pytest.raises(ChaskiError, match="no activity 'nope'"):
            wc.start("left", "nope", 1, 2)
        wc.start("left", "loc1", 8, 10)
        with pytest.raises(ChaskiError, match="left is busy with loc1"):
            wc.start("left", "loc2", 8, 10)
    finally:
        wc.close()
    with pytest.raises(ChaskiError, match="'middle' is not one of the plan's agents"):
        Workcell(PLAN, slow={"middle": 2})
    doc = plan_to_dict(PLAN)
    doc["motions"]["loc1"] = {"motion": "remove_ball", "location": 7}
    del doc["motions"]["loc2"]
    with pytest.raises(PlanError) as exc:
        Workcell(parse_plan(doc, "p.yaml"))
    text = str(exc.value)
    assert "p.yaml: motions.loc1.location: the workcell has no location 7" in text
    assert "none for loc2" in text


def test_snapshots_show_both_arms_and_a_gif_is_written(tmp_path: Path) -> None:
    wc = Workcell(PLAN)
    try:
        frames = [snapshot(wc.world)]
        now = wc.time
        wc.start("left", "loc1", now + 8, now + 10)
        while wc.runs:
            wc.step()
            if wc.world.steps % 480 == 0:
                frames.append(snapshot(wc.world, caption=f"t = {wc.time:.1f} s"))
        img = frames[0]
        assert img.size == (640, 480)
        px = img.load()
        colours = [px[x, y] for x in range(0, 640, 2) for y in range(0, 480, 2)]

        def share(rgb: tuple[int, int, int], tol: int = 40) -> float:
            return sum(all(abs(c - r) <= tol for c, r in zip(p, rgb, strict=True)) for p in colours) / len(colours)

        assert share((140, 178, 242)) > 0.005  # the left arm's blue shell
        assert share((250, 173, 102)) > 0.005  # the right arm's orange shell
        assert share((200, 25, 20), 60) > 0.0005  # red balls
        gif = save_gif(frames, tmp_path / "run.gif")
        with Image.open(gif) as g:
            assert g.n_frames == len(frames) >= 5
    finally:
        wc.close()


def test_pybullet_prints_nothing_on_stdout() -> None:
    code = "from chaski_core.plan import load_plan; from chaski_sim.workcell import Workcell; Workcell(load_plan('plans/barrett_two_arm.yaml')).close()"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout == "" and out.stderr == ""


def test_a_goal_delivered_late_is_timed_from_its_commanded_start() -> None:
    wc = Workcell(PLAN)
    try:
        for _ in range(360):  # 1.5 s pass between the dispatcher's start and the goal's arrival
            wc.step()
        commanded = wc.time - 1.5
        wc.start("left", "loc1", commanded + 8, commanded + 10, commanded)
        [out] = wc.run_until_idle()
        assert out.success and out.finish == pytest.approx(commanded + 8, abs=1e-9)
        # too late to make up: at most 40 % of the pace is caught up, so 6 s late on 8 s ends late
        commanded = wc.time - 6.0
        wc.start("left", "loc2", commanded + 8, commanded + 10, commanded)
        [out] = wc.run_until_idle()
        assert not out.success and out.finish > commanded + 10
    finally:
        wc.close()
