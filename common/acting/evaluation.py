"""Playing evaluation episodes: the agent searches without noise and plays the most visited action.

`evaluate` (one-player environments: the returns) and `play_match` (board games: the outcomes against a
fixed opponent of `zenzero.games.opponents`, half the games as each side) serve the evaluator service and
`zenzero eval` (zenzero.tools.eval); both play through the env-stepping loop of `zenzero.envs.batch`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, TypeVar

import numpy as np

from zenzero.acting.agent import Agent
from zenzero.acting.baselines import make_baseline
from zenzero.acting.rating import ladder_ratings, rate
from zenzero.config import Config, EnvConfig, EvaluatorConfig
from zenzero.envs.base import Env, Wrapper
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import make_env
from zenzero.envs.multiagent import AgentSteps, team_of
from zenzero.games import make_game
from zenzero.games.opponents import Opponent, make_opponent, play_games

T = TypeVar("T")


class Recorder(Wrapper):
    """An env wrapper that keeps a rendering of every state it shows: `frames` [H, W, 3] uint8, the reset
    state then one after each step (an episode of T steps gives T + 1 frames), each with the step and the
    return so far in its top-left corner (which also keeps GIF writers from merging two frames that look
    the same). `draw(env, frame, step, total)` is given by the caller (zenzero.tools.eval)."""

    def __init__(self, env: Env, draw: Callable):
        super().__init__(env)  # a MultiAgentEnv is recorded as one, the return summed over its agents
        self.draw = draw
        self.frames: list[np.ndarray] = []
        self.total = 0.0

    def _capture(self) -> None:
        self.frames.append(self.draw(self.env, len(self.frames), self.total))

    def reset(self, seed=None):
        step = self.env.reset(seed=seed)
        self.total = 0.0
        self._capture()
        return step

    def step(self, action):
        step = self.env.step(action)
        self.total += sum(s.reward for s in step.acted.values()) if isinstance(step, AgentSteps) else step.reward
        self._capture()
        return step


@dataclass(frozen=True)
class EpisodeReturns:
    """The returns of evaluation episodes, per agent.

    per_agent    [E, S]: the return of each agent slot in each episode (NaN where no agent took part); S is 1
                 for one-agent environments
    agent_names  the S slots' agents (`zenzero.envs.multiagent`)
    """

    per_agent: np.ndarray
    agent_names: tuple[str, ...]

    @property
    def totals(self) -> list[float]:
        """Returns each episode's return: the sum over its agents (the team's return for many agents)."""
        return [float(x) for x in np.nansum(self.per_agent, axis=1)]

    def teams(self) -> dict[str, list[float]]:
        """Returns per team (`team_of`), each episode's sum over the team's agents."""
        teams: dict[str, list[int]] = {}
        for slot, name in enumerate(self.agent_names):
            teams.setdefault(team_of(name), []).append(slot)
        return {team: [float(x) for x in np.nansum(self.per_agent[:, slots], axis=1)] for team, slots in teams.items()}


def evaluate(env_config: EnvConfig, agent: Agent, episodes: int, seed: int,
             should_continue: Callable[[], bool] = lambda: True, first_env: Env | None = None, *,
             team: str | None = None, opponent: Agent | None = None,
             progress: Callable[[int, int], None] | None = None,
             num_envs: int = EvaluatorConfig.num_envs) -> EpisodeReturns | None:
    """Returns the returns of `episodes` episodes (seeds seed, seed + 1, ...), or None if stopped first.
    They are played `num_envs` at a time (`evaluator.num_envs`: only so many envs are open at once, and
    their searches are one batch), in seed order. `first_env` (a Recorder, say) plays the first episode
    instead of a new env. Every agent of a multi-agent env plays by `agent`, all of them searched in one
    batch; with `team`, only that team's agents do, and the others play by `opponent` (a baseline, say).
    `progress(finished, episodes)` is called before each step.

    Only the episodes (and agents) still running are searched, so the batch shrinks as they end.
    """
    rounds = _in_rounds(episodes, num_envs, progress, lambda indices, round_progress: _evaluate_together(
        env_config, agent, indices, seed, should_continue, first_env if indices.start == 0 else None,
        team=team, opponent=opponent, progress=round_progress))
    if rounds is None:
        return None
    return EpisodeReturns(np.concatenate([r.per_agent for r in rounds]), rounds[0].agent_names)


def _in_rounds(total: int, num_envs: int, progress: Callable[[int, int], None] | None,
               play: Callable[[range, Callable[[int], None] | None], T | None]) -> list[T] | None:
    """Plays `total` episodes (or games) `num_envs` at a time: `play(indices, round_progress)` plays the
    round of `indices` all at once, `round_progress(finished)` reporting its count as the whole's
    `progress(finished, total)`. Returns the rounds' results in order, or None if a round was stopped."""
    if num_envs < 1:
        raise ValueError(f"num_envs: expected at least 1, got {num_envs}")
    rounds = []
    for start in range(0, total, num_envs):
        played = play(range(start, min(total, start + num_envs)),
                      None if progress is None else lambda finished, before=start: progress(before + finished, total))
        if played is None:
            return None
        rounds.append(played)
    return rounds


def _evaluate_together(env_config: EnvConfig, agent: Agent, indices: range, seed: int,
                       should_continue: Callable[[], bool], first_env: Env | None, *, team: str | None,
                       opponent: Agent | None, progress: Callable[[int], None] | None) -> EpisodeReturns | None:
    """`evaluate` for the episodes `indices`, all played at once."""
    envs = [first_env if first_env is not None and k == 0 else make_env(env_config, training=False)
            for k in range(len(indices))]
    batch = EnvBatch(envs, [seed + i for i in indices], auto_reset=False)
    mine = None if team is None else np.array([team_of(name) == team for name in batch.agent_names])
    try:
        while len(active := batch.active):
            if not should_continue():
                return None
            if progress is not None:
                progress(len(indices) - len(np.unique(active // batch.slots)))
            if mine is None:
                batch.step(agent.act(batch.observe(active), temperature=None).actions, active)
                continue
            own = mine[active % batch.slots]
            actions: list = [None] * len(active)
            for player, rows in ((agent, np.flatnonzero(own)), (opponent, np.flatnonzero(~own))):
                if len(rows):
                    for k, action in zip(rows, player.act(batch.observe(active[rows]), temperature=None).actions):
                        actions[k] = action
            batch.step(np.stack(actions), active)
        return EpisodeReturns(batch.episode_returns(), batch.agent_names)
    finally:
        batch.close()


def return_metrics(returns: EpisodeReturns, prefix: str = "eval_") -> dict[str, float]:
    """Returns the metrics of one evaluation round's returns (what the evaluator publishes): the mean and
    std of the episodes' returns, and for many agents each agent's mean return
    (`eval_agent_return_<agent>`) and, where the agents form several teams, each team's
    (`eval_team_return_<team>`). `prefix` names another source (a baseline's)."""
    totals = returns.totals
    metrics = {f"{prefix}return_mean": float(np.mean(totals)), f"{prefix}return_std": float(np.std(totals)),
               f"{prefix}episodes": len(totals)}
    if len(returns.agent_names) > 1:
        for slot, name in enumerate(returns.agent_names):
            column = returns.per_agent[:, slot]
            if np.isfinite(column).any():
                metrics[f"{prefix}agent_return_{name}"] = float(np.nanmean(column))
        teams = returns.teams()
        if len(teams) > 1:
            metrics.update({f"{prefix}team_return_{team}": float(np.mean(v)) for team, v in teams.items()})
    return metrics


def play_match(env_config: EnvConfig, agent: Agent, opponent: Opponent, games: int, seed: int,
               should_continue: Callable[[], bool] = lambda: True,
               progress: Callable[[int, int], None] | None = None,
               num_envs: int = EvaluatorConfig.num_envs) -> list[tuple[int, float]] | None:
    """Plays `games` games of a board game against `opponent` (game i from seed + i), the agent moving first
    (as player 0) in the even-numbered ones; returns per game (the agent's player, its outcome: 1 win, 0
    draw, -1 loss), or None if stopped first. They are played `num_envs` at a time (`evaluator.num_envs`, as
    in `evaluate`), the agent's moves searched in one batch per turn; `progress(finished, games)` is called
    before each turn."""
    rng = np.random.default_rng(seed)
    rounds = _in_rounds(games, num_envs, progress, lambda indices, round_progress: _play_together(
        env_config, agent, opponent, indices, seed, rng, should_continue, round_progress))
    return None if rounds is None else [result for played in rounds for result in played]


def _play_together(env_config: EnvConfig, agent: Agent, opponent: Opponent, indices: range, seed: int,
                   rng: np.random.Generator, should_continue: Callable[[], bool],
                   progress: Callable[[int], None] | None) -> list[tuple[int, float]] | None:
    """`play_match` for the games `indices`, all played at once."""
    agent_player = np.array(indices) % 2
    batch = EnvBatch([make_env(env_config, training=False) for _ in indices], [seed + i for i in indices],
                     auto_reset=False)
    try:
        while len(active := batch.active):
            if not should_continue():
                return None
            if progress is not None:
                progress(len(indices) - len(active))
            observed = batch.observe(active)
            mine = observed.to_play == agent_player[active]
            if mine.any():
                batch.step(agent.act(observed.select(np.flatnonzero(mine)), temperature=None).actions, active[mine])
            for row, game in zip(active[~mine], [g for g, m in zip(observed.games, mine) if not m]):
                batch.step(np.array([opponent(game, rng)]), np.array([row]))
        return [(int(player), float(env.game().outcome(int(player)))) for player, env in zip(agent_player, batch.envs)]
    finally:
        batch.close()


def match_metrics(results: list[tuple[int, float]]) -> dict[str, float]:
    """Returns the metrics of one round of games against an opponent: the mean outcome as the round's
    return (1 win, 0 draw, -1 loss), and win, draw and loss rates overall and as each side (first: the
    agent moved first)."""
    outcomes = np.array([o for _, o in results])
    players = np.array([p for p, _ in results])
    metrics = {"eval_return_mean": float(outcomes.mean()), "eval_return_std": float(outcomes.std()),
               "eval_episodes": len(results)}
    for side, rows in (("", np.ones(len(results), bool)), ("first_", players == 0), ("second_", players == 1)):
        if rows.any():
            for name, value in (("win", 1.0), ("draw", 0.0), ("loss", -1.0)):
                metrics[f"eval_{side}{name}_rate"] = float((outcomes[rows] == value).mean())
    return metrics


class Ladder:
    """A fixed ladder of opponents (`evaluator.ladder`) rated once from a round robin among themselves
    (`ladder_games` games a pair); `rate(agent)` plays `ladder_games` games against each member and returns
    the agent's rating on the ladder's scale (the first member at 0) and its score against each."""

    def __init__(self, env_config: EnvConfig, names: list[str], games: int, seed: int,
                 num_envs: int = EvaluatorConfig.num_envs):
        self.env_config, self.names, self.games, self.seed = env_config, list(names), games, seed
        self.num_envs = num_envs
        self.members = [make_opponent(name, seed=seed) for name in self.names]
        rng = np.random.default_rng(seed)

        def new_game():
            return make_game(env_config.id, **env_config.kwargs)

        scores = {(i, j): [(o + 1) / 2 for o in play_games(new_game, self.members[i], self.members[j], games, rng)]
                  for i in range(len(self.members)) for j in range(i + 1, len(self.members))}
        self.ratings = ladder_ratings(len(self.members), scores)

    def rate(self, agent: Agent, should_continue: Callable[[], bool] = lambda: True) -> dict[str, float] | None:
        games, metrics = [], {}
        for name, member, rating in zip(self.names, self.members, self.ratings):
            results = play_match(self.env_config, agent, member, self.games, self.seed, should_continue,
                                 num_envs=self.num_envs)
            if results is None:
                return None
            scores = [(o + 1) / 2 for _, o in results]
            games += [(rating, s) for s in scores]
            metrics[f"eval_score_vs_{name}"] = float(np.mean(scores))
        return {"eval_elo": rate(games), **metrics}


def evaluation_round(config: Config, agent: Agent, num_players: int, seed: int,
                     should_continue: Callable[[], bool] = lambda: True,
                     ladder: Ladder | None = None) -> dict[str, float] | None:
    """Plays one evaluation round as the evaluator does (`evaluator.episodes` episodes, or games against
    `evaluator.opponent` in a two-player game, and against the ladder's members when there is one; where the
    agents form teams, each team again against each baseline of `evaluator.versus`: its return there is
    `eval_vs_<baseline>_team_return_<team>`); returns its metrics, or None if stopped first."""
    ecfg = config.evaluator
    if num_players == 2:
        opponent = make_opponent(ecfg.opponent, simulations=ecfg.opponent_simulations, seed=seed)
        results = play_match(config.env, agent, opponent, ecfg.episodes, seed, should_continue,
                             num_envs=ecfg.num_envs)
        if results is None:
            return None
        rated = ladder.rate(agent, should_continue) if ladder is not None else {}
        return None if rated is None else {**match_metrics(results), **rated}
    returns = evaluate(config.env, agent, ecfg.episodes, seed, should_continue, num_envs=ecfg.num_envs)
    if returns is None:
        return None
    metrics = return_metrics(returns)
    teams = returns.teams()
    for name in ecfg.versus if len(teams) > 1 else ():
        for team in teams:
            baseline = make_baseline(name, agent.action, config.env.kwargs, np.random.default_rng(seed))
            played = evaluate(config.env, agent, ecfg.episodes, seed, should_continue, team=team, opponent=baseline,
                              num_envs=ecfg.num_envs)
            if played is None:
                return None
            metrics[f"eval_vs_{name}_team_return_{team}"] = float(np.mean(played.teams()[team]))
    return metrics
