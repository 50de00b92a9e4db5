"""GoBigger (OpenDILab's agar.io-like game, `gobigger` 0.2.1) behind `MultiAgentEnv`, as the LightZero paper
plays it: `env.id` `gobigger/<config>` names a module of `gobigger.configs` of the standard (`st_`) game, such
as `gobigger/st_t2p2` (2 teams of 2 players on a 64x64 map, 3,600 frames).

Agents. Every player is a slot, named `team<t>_<k>` (`team0_0, team0_1, team1_0, team1_1` in T2P2), so that
`team_of` gives its team. A player that is eaten whole respawns at once, so every player takes part in the
whole episode. The episode has no terminal state: it ends at GoBigger's frame limit, every agent truncated.
One step is `frames_per_step` frames (an `env.kwargs` key; 2, as in GoBigger's own env), the action applied
in the first of them (as GoBigger's env does). `env.kwargs` may set `frame_limit`, in frames (GoBigger's own
setting; 3,600 in T2P2), to shorten the episodes of tests and short runs, and the table's caps below.

Observations: a table of entities [E, F] float32, the convention of `zenzero.models.sets`, so that one
network with a permutation-invariant set encoder reads it whatever the number of balls:
- rows: row 0 holds the player's own and global features; then the player's own clones (up to `max_own`,
  16 by default), its teammates' clones (`max_teammates`, 16), the opponents' clones (`max_opponents`, 32),
  food (`max_food`, 32), spores (`max_spores`, 16) and thorns (`max_thorns`, 8), each kind the nearest to
  the player first; the rows a kind leaves unused are zeros (padding). E = 1 + the caps (121 by default);
- columns: column 0 is 1 for a present row and 0 for padding; columns 1..7 a one-hot of the row's type
  (`ROW_TYPES`); the last `NUM_FEATURES` columns the row's features (F = 18):
  - a ball's, in the player's frame: its position relative to the player's centroid (the centre of its
    vision window) and its distance, in units of half the window's width; its radius in the same unit;
    its score / `SCORE_SCALE`; its velocity / `VELOCITY_SCALE`; a clone's direction (a unit vector; 0 for
    the other balls); and log(its score / the score of the player's biggest clone) (a ball can eat another
    that has less than 1 / 1.3 of its score);
  - row 0's: the fraction of the episode's frames left, the player's score, its team's and the best other
    team's (/ `SCORE_SCALE`), can_eject and can_split (0 or 1), its number of clones / the most it may
    have, its centroid's position on the map (/ the map's width and height), and half the window's width /
    the map's width.
Everything GoBigger returns is validated: a malformed field is an EnvError that names it.

Actions: 27 discrete, `action = 9 * kind + move`: kind 0 moves, 1 also ejects a spore from every clone, 2
also splits every clone; move k < 8 heads in direction (cos, sin) of k * 45 degrees in map coordinates (0:
+x, 2: +y), move 8 gives no direction (the clones drift, and eject or split along their own directions).
Eject actions are legal when GoBigger says the player can eject (a clone of score above 3,200), split
actions when it can split; moves always are.

Rewards: GoBigger scores teams, and so does this: each player's reward is its team's score change in the
step (the sum of its clones' scores) / `REWARD_SCALE` (eating a food ball: +1).

Seeding: `reset(seed)` makes a new GoBigger server of that seed (its `seed()` leaves the managers with the
old generator) and gives its clones their own generator derived from the seed (GoBigger's clones draw the
direction of a clone at rest from the global `random`), so that a seed fixes the whole episode and the
ones after it that `reset()` starts.
"""

from __future__ import annotations

import copy
import importlib
import random
from contextlib import contextmanager

import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError, TimeStep, check_reward
from zenzero.envs.multiagent import AgentSteps
from zenzero.specs import EnvSpec

PREFIX = "gobigger/"
INSTALL = "pip install --no-deps gobigger==0.2.1 && pip install easydict numexpr lz4 opencv-python-headless"

ROW_TYPES = ("global", "own", "teammate", "opponent", "food", "spore", "thorns")
NUM_FEATURES = 10
FIRST_FEATURE = 1 + len(ROW_TYPES)  # the column of a row's first feature

MOVES = 9                          # 8 directions, then no direction
ACTION_KINDS = ("move", "eject", "split")
NUM_ACTIONS = MOVES * len(ACTION_KINDS)
_DIRECTIONS = [(float(np.cos(k * np.pi / 4)), float(np.sin(k * np.pi / 4))) for k in range(8)] + [(None, None)]

REWARD_SCALE = 100.0    # a food ball's score
SCORE_SCALE = 10_000.0  # T2P2's players start at 13,000
VELOCITY_SCALE = 10.0   # clones move at up to about 20 map units a second, spores start at 30

_WIDTHS = {"clone": 10, "food": 4, "spore": 7, "thorns": 6}  # numbers per ball in GoBigger's `overlap`
_COLUMNS = {"clone": 8, "food": 4, "spore": 6, "thorns": 6}   # of them: x, y, radius, score, velocity, direction
_BALLS = ("food", "spore", "thorns")                          # the kinds of balls besides clones


class GoBiggerEnv:
    """A GoBigger game of the standard kind behind `MultiAgentEnv` (see the module's doc)."""

    def __init__(self, config: EnvConfig, *, frame_limit: int | None = None, frames_per_step: int = 2,
                 max_own: int = 16, max_teammates: int = 16, max_opponents: int = 32, max_food: int = 32,
                 max_spores: int = 16, max_thorns: int = 8):
        self.env_id = config.id
        name = config.id[len(PREFIX):]
        if not name.startswith("st_"):
            raise EnvError(f"env.id {config.id!r}: expected gobigger/<config> with a config of the standard game "
                           "(st_...) of gobigger.configs, such as gobigger/st_t2p2")
        try:
            from gobigger.server import Server
        except ImportError as exc:
            raise EnvError(f"env.id {config.id!r}: GoBigger needs gobigger ({exc}): {INSTALL}") from None
        try:
            cfg = copy.deepcopy(getattr(importlib.import_module(f"gobigger.configs.{name}"), name))
        except (ImportError, AttributeError):
            raise EnvError(f"env.id {config.id!r}: gobigger.configs has no config {name!r} (st_t2p2, st_t3p2, "
                           "...)") from None
        caps = {"max_own": max_own, "max_teammates": max_teammates, "max_opponents": max_opponents,
                "max_food": max_food, "max_spores": max_spores, "max_thorns": max_thorns}
        least = {"frames_per_step": (frames_per_step, 1), **{key: (cap, 0) for key, cap in caps.items()}}
        if frame_limit is not None:
            least["frame_limit"] = (frame_limit, 1)
        for key, (value, low) in least.items():
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise EnvError(f"env.kwargs.{key}: expected an integer of at least {low}, got {value!r}")
        if frame_limit is not None:
            cfg.frame_limit = frame_limit
        self._Server, self._cfg = Server, cfg
        self.frames_per_step = frames_per_step
        self.frame_limit = int(cfg.frame_limit)
        self.part_num_max = int(cfg.manager_settings.player_manager.ball_settings.part_num_max)
        self._clone_ball = importlib.import_module("gobigger.balls.clone_ball")
        self._new_game(None)
        self._server("reset")  # GoBigger makes its players in its first reset
        self.players: list[int] = []     # the player id of each slot
        self.teams: dict[int, int] = {}  # player id -> its team
        names = []
        for team, players in self.server.get_team_infos():
            for k, player in enumerate(players):
                self.players.append(int(player))
                self.teams[int(player)] = int(team)
                names.append(f"team{team}_{k}")
        self.agent_names = tuple(names)
        # the kinds' row blocks of the table, in the order of ROW_TYPES after row 0
        self.caps = (max_own, max_teammates, max_opponents, max_food, max_spores, max_thorns)
        self.offsets = np.cumsum((1, *self.caps))[:-1]
        self.spec = EnvSpec.discrete((1 + sum(self.caps), FIRST_FEATURE + NUM_FEATURES), NUM_ACTIONS)
        self._legal = {(eject, split): np.repeat([True, eject, split], MOVES)
                       for eject in (False, True) for split in (False, True)}
        self._scores: dict[int, float] = {}

    def _new_game(self, seed: int | None) -> None:
        """Makes a new GoBigger server of `seed` (None: a random one) and the clones' generator."""
        self.server = self._Server(cfg=copy.deepcopy(self._cfg), seed=seed)
        self._rng = random.Random(None if seed is None else f"{seed}/clones")

    @contextmanager
    def _clones_draw_from_own_generator(self):
        """Within this, GoBigger's clone balls draw from this env's generator instead of the global `random`
        (the envs of a process step one at a time, each with its own)."""
        saved = self._clone_ball.random
        self._clone_ball.random = self._rng
        try:
            yield
        finally:
            self._clone_ball.random = saved

    def _server(self, method: str, *args):
        """Returns the server's `method(...)`; raises EnvError naming the env for whatever GoBigger raises."""
        try:
            with self._clones_draw_from_own_generator():
                return getattr(self.server, method)(*args)
        except Exception as exc:
            raise EnvError(f"env.id {self.env_id!r}: GoBigger's {method} raised {type(exc).__name__}: {exc}") from exc

    def reset(self, seed: int | None = None) -> dict[int, TimeStep]:
        if seed is not None:
            self._new_game(seed)
        self._server("reset")
        glob, players = self._observe()
        self._scores = self._leaderboard(glob)
        return {slot: self._timestep(slot, glob, players) for slot in range(len(self.players))}

    def step(self, actions: dict[int, np.ndarray]) -> AgentSteps:
        if sorted(actions) != list(range(len(self.players))):
            raise EnvError(f"env.id {self.env_id!r}: a step needs an action for every player (slots "
                           f"{list(range(len(self.players)))}), got slots {sorted(actions)}")
        native = {self.players[slot]: self._native(action) for slot, action in actions.items()}
        for frame in range(self.frames_per_step):
            done = self._server("step", native if frame == 0 else None)
            if done:
                break
        glob, players = self._observe()
        scores = self._leaderboard(glob)
        gains = {team: check_reward((scores[team] - self._scores[team]) / REWARD_SCALE, self.env_id)
                 for team in scores}
        self._scores = scores
        return AgentSteps({slot: self._timestep(slot, glob, players, gains[self.teams[player]], bool(done))
                           for slot, player in enumerate(self.players)}, {})

    def _native(self, action: np.ndarray) -> list:
        """Returns an action index as GoBigger's [direction_x, direction_y, action_type]."""
        index = int(action)
        if not 0 <= index < NUM_ACTIONS:
            raise EnvError(f"env.id {self.env_id!r}: action {index} outside [0, {NUM_ACTIONS})")
        kind, move = divmod(index, MOVES)
        return [*_DIRECTIONS[move], kind]

    def _observe(self) -> tuple[dict, dict]:
        """Returns GoBigger's global state and player states, checked for the fields the table reads."""
        try:
            glob, players, _ = self._server("obs")
        except (TypeError, ValueError):
            raise EnvError(f"env.id {self.env_id!r}: GoBigger's obs() is not (global_state, player_states, "
                           "info)") from None
        if not isinstance(glob, dict) or not isinstance(players, dict):
            raise EnvError(f"env.id {self.env_id!r}: GoBigger's obs() gave a global state or player states that "
                           "are not dicts")
        missing = [p for p in self.players if p not in players]
        if missing:
            raise EnvError(f"env.id {self.env_id!r}: GoBigger's player_states has no players {missing}")
        frame = glob.get("last_frame_count")
        if not isinstance(frame, int) or not 0 <= frame <= self.frame_limit:
            raise EnvError(f"env.id {self.env_id!r}: global_state['last_frame_count'] {frame!r} is not a frame "
                           f"in [0, {self.frame_limit}]")
        border = glob.get("border")
        if not (isinstance(border, (list, tuple)) and len(border) == 2 and all(_positive(b) for b in border)):
            raise EnvError(f"env.id {self.env_id!r}: global_state['border'] {border!r} is not the map's positive "
                           "width and height")
        return glob, players

    def _leaderboard(self, glob: dict) -> dict[int, float]:
        """Returns each team's score from the global state's leaderboard."""
        board = glob.get("leaderboard")
        teams = set(self.teams.values())
        if not isinstance(board, dict) or not teams <= set(board):
            raise EnvError(f"env.id {self.env_id!r}: global_state['leaderboard'] {board!r} is not a dict of the "
                           f"teams {sorted(teams)}' scores")
        scores = {team: _number(board[team]) for team in teams}
        bad = {team: board[team] for team, score in scores.items() if score is None}
        if bad:
            raise EnvError(f"env.id {self.env_id!r}: global_state['leaderboard'] holds scores that are not finite "
                           f"numbers: {bad}")
        return scores

    def _timestep(self, slot: int, glob: dict, players: dict, reward: float = 0.0, truncated: bool = False) -> TimeStep:
        player = self.players[slot]
        state = players[player]
        where = f"env.id {self.env_id!r}: player {self.agent_names[slot]} (GoBigger's {player})"
        if not isinstance(state, dict):
            raise EnvError(f"{where}: its state is a {type(state).__name__}, not a dict")
        flags = [state.get(key) for key in ("can_eject", "can_split")]
        if not all(isinstance(flag, (bool, np.bool_)) for flag in flags):
            raise EnvError(f"{where}: can_eject {flags[0]!r} and can_split {flags[1]!r} are not booleans")
        table = self._table(player, glob, state, where)
        return TimeStep(table, self._legal[bool(flags[0]), bool(flags[1])], reward=reward, truncated=truncated)

    def _table(self, player: int, glob: dict, state: dict, where: str) -> np.ndarray:
        """Returns the player's entity table [E, F] (see the module's doc)."""
        rectangle = state.get("rectangle")
        window = _numbers(rectangle, 4)
        if window is None or window[2] <= window[0] or window[3] <= window[1]:
            raise EnvError(f"{where}: rectangle {rectangle!r} is not a vision window (left, top, right, bottom) of "
                           "finite numbers")
        score = _number(state.get("score"))
        if score is None:
            raise EnvError(f"{where}: score {state.get('score')!r} is not a finite number")
        overlap = state.get("overlap")
        if not isinstance(overlap, dict):
            raise EnvError(f"{where}: overlap is a {type(overlap).__name__}, not a dict")
        balls = {field: _balls(overlap.get(field), width, f"{where}: overlap[{field!r}]")
                 for field, width in _WIDTHS.items()}
        clones = balls["clone"]
        team = self.teams[player]
        mine = clones[:, 8] == player
        centre = np.array([(window[0] + window[2]) / 2, (window[1] + window[3]) / 2])
        half = (window[2] - window[0]) / 2
        biggest = clones[mine, 3].max() if mine.any() else max(score, 1.0)
        # every ball as (x, y, radius, score, velocity, a clone's direction), and its row type
        shown = np.zeros((sum(len(rows) for rows in balls.values()), 8))
        at = 0
        for field in ("clone", *_BALLS):
            columns = _COLUMNS[field]
            shown[at:at + len(balls[field]), :columns] = balls[field][:, :columns]
            at += len(balls[field])
        types = np.concatenate([np.where(mine, 1, np.where(clones[:, 9] == team, 2, 3))]
                               + [np.full(len(balls[field]), ROW_TYPES.index(field)) for field in _BALLS])
        features = _ball_features(shown, centre, half, biggest)
        order = np.lexsort((features[:, 2], types))  # by type, the nearest first
        counts = np.bincount(types, minlength=len(ROW_TYPES))
        starts = np.cumsum(counts) - counts

        table = np.zeros(self.spec.obs_shape, np.float32)
        others = [s for t, s in self._scores.items() if t != team]
        (width, height), frames_left = glob["border"], self.frame_limit - glob["last_frame_count"]
        table[0, :2] = 1.0  # present, of the type "global"
        table[0, FIRST_FEATURE:] = (frames_left / self.frame_limit, score / SCORE_SCALE,
                                    self._scores[team] / SCORE_SCALE, max(others, default=0.0) / SCORE_SCALE,
                                    float(state["can_eject"]), float(state["can_split"]),
                                    int(mine.sum()) / self.part_num_max, centre[0] / width, centre[1] / height,
                                    half / width)
        for kind, (cap, offset) in enumerate(zip(self.caps, self.offsets), start=1):
            chosen = order[starts[kind]:starts[kind] + min(counts[kind], cap)]
            rows = slice(offset, offset + len(chosen))
            table[rows, 0] = 1.0
            table[rows, 1 + kind] = 1.0
            table[rows, FIRST_FEATURE:] = features[chosen]
        if not np.isfinite(table).all():
            raise EnvError(f"{where}: its observation holds NaN or infinite values")
        return table

    def game(self) -> None:
        return None

    def render(self) -> None:
        return None

    def close(self) -> None:
        self.server.close()


def _ball_features(balls: np.ndarray, centre: np.ndarray, half: float, biggest: float) -> np.ndarray:
    """Returns the features [N, NUM_FEATURES] of balls [N, 8] (x, y, radius, score, velocity, a clone's
    direction; zeros where a kind has none) in a player's frame (see the module's doc)."""
    features = np.empty((len(balls), NUM_FEATURES))
    offset = (balls[:, :2] - centre) / half
    features[:, :2] = offset
    features[:, 2] = np.hypot(offset[:, 0], offset[:, 1])
    features[:, 3] = balls[:, 2] / half
    features[:, 4] = balls[:, 3] / SCORE_SCALE
    features[:, 5:7] = balls[:, 4:6] / VELOCITY_SCALE
    features[:, 7:9] = balls[:, 6:8]
    features[:, 9] = np.log(balls[:, 3] / biggest)
    return features


def _balls(rows, width: int, where: str) -> np.ndarray:
    """Returns a list of GoBigger's balls as an array [N, width]; raises EnvError naming `where` if it is not
    a list of `width` finite numbers per ball, with positive radii and scores."""
    if not isinstance(rows, list):
        raise EnvError(f"{where} is a {type(rows).__name__}, not a list of balls")
    if not rows:
        return np.zeros((0, width))
    try:
        array = np.asarray(rows, np.float64)
    except (TypeError, ValueError):
        raise EnvError(f"{where} is not a list of balls of {width} numbers each") from None
    if array.ndim != 2 or array.shape[1] != width:
        raise EnvError(f"{where} holds balls of shape {array.shape[1:]}, expected ({width},)")
    if not np.isfinite(array).all():
        raise EnvError(f"{where} holds NaN or infinite values")
    if (array[:, 2:4] <= 0).any():
        raise EnvError(f"{where} holds a ball whose radius or score is not positive")
    return array


def _number(value) -> float | None:
    """Returns `value` as a float if it is a finite number, else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    return float(value) if np.isfinite(value) else None


def _numbers(values, count: int) -> list[float] | None:
    """Returns `values` as floats if they are `count` finite numbers, else None."""
    if not isinstance(values, (list, tuple)) or len(values) != count:
        return None
    numbers = [_number(v) for v in values]
    return None if any(n is None for n in numbers) else numbers


def _positive(value) -> bool:
    number = _number(value)
    return number is not None and number > 0
