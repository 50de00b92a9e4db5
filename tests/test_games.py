"""The board games (OpenSpiel's rules behind zenzero.games), their observations and notation, the fixed
opponents, and matches against them."""

import numpy as np
import pytest

from zenzero.acting.evaluation import match_metrics, play_match
from zenzero.algorithms import make_agent
from zenzero.config import EnvConfig, load_config
from zenzero.envs.adapters import GameEnv
from zenzero.envs.base import EnvError
from zenzero.envs.batch import EnvBatch
from zenzero.games import TicTacToe, make_game
from zenzero.games.opponents import LookaheadPlayer, PerfectPlayer, make_opponent
from zenzero.testing.fakes import UniformModel

CARTPOLE = "configs/cartpole_muzero.yaml"
# a Connect Four game that fills the board without four in a row (found by random play, checked here)
CONNECT_FOUR_DRAW = "555054466351352123041430222100021613443666"


def play(game, moves: list[str]):
    for move in moves:
        game.step(game.parse_action(move))
    return game


def assert_won_by_last_mover(game):
    assert game.is_terminal() and game.terminal_value() == -1.0 and not game.legal_mask().any()


@pytest.mark.parametrize("cells", [(0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8),
                                   (2, 4, 6)])
@pytest.mark.parametrize("winner", [0, 1])
def test_tictactoe_is_won_by_three_in_every_line_for_either_player(cells, winner):
    others = [c for c in range(9) if c not in cells]
    # the loser's stones go where they make no line of their own: two of the others, not in one line
    game = TicTacToe()
    if winner == 1:
        game.step(next(c for c in others if game.legal_mask()[c]))
    loser_cells = [c for c in others if c not in game_cells(game)]
    for i, cell in enumerate(cells):
        game.step(cell)
        if i < 2:
            game.step(next(c for c in loser_cells if game.legal_mask()[c] and not _completes_line(game, c)))
    assert_won_by_last_mover(game)
    assert game.to_play() == 1 - winner


def game_cells(game) -> set[int]:
    stones = game.stones().reshape(2, 9)
    return set(np.flatnonzero(stones.any(0)).tolist())


def _completes_line(game, cell) -> bool:
    child = game.clone()
    child.step(cell)
    return child.is_terminal()


def test_tictactoe_positions_from_strings_and_a_full_board_draw():
    game = TicTacToe.from_string("xoxxooo.x")
    assert game.to_play() == 0 and not game.is_terminal()
    game.step(game.parse_action("b1"))  # the last cell, bottom middle
    assert game.is_terminal() and game.terminal_value() == 0.0
    with pytest.raises(ValueError, match="not a TicTacToe position"):
        TicTacToe.from_string("xxx......")


@pytest.mark.parametrize("moves", [
    ["1", "1", "2", "2", "3", "3", "4"],                    # a row
    ["1", "2", "1", "2", "1", "2", "1"],                    # a column
    ["1", "2", "2", "3", "3", "4", "3", "4", "4", "7", "4"],  # a rising diagonal
    ["7", "6", "6", "5", "5", "4", "5", "4", "4", "1", "4"],  # a falling diagonal
])
def test_connect_four_is_won_by_four_in_every_direction(moves):
    game = play(make_game("connect_four"), moves)
    assert_won_by_last_mover(game)
    assert game.to_play() == 1  # X (player 0) made the last move


def test_connect_four_full_board_draw_and_full_columns():
    game = make_game("connect_four")
    for i, column in enumerate(CONNECT_FOUR_DRAW):
        assert not game.is_terminal()
        game.step(int(column))
        if i == 13:  # the sixth stone in column 6 (action 5)
            assert not game.legal_mask()[5] and game.parse_action("6") == 5
    assert game.is_terminal() and game.terminal_value() == 0.0
    assert (game.stones().sum(0) == 1).all()


@pytest.mark.parametrize("size", [6, 15])
@pytest.mark.parametrize("direction", [(0, 1), (1, 0), (1, 1), (1, -1)])
def test_gomoku_is_won_by_five_in_every_direction(size, direction):
    game = make_game("gomoku", size=size)
    dr, dc = direction
    start_c = 0 if dc >= 0 else 4
    line = [(r * dr, start_c + r * dc) for r in range(5)]
    elsewhere = [(size - 1, c) for c in range(size)] if dr else [(r, size - 1) for r in range(1, size)]
    elsewhere = [cell for cell in elsewhere if cell not in line]
    for i, (r, c) in enumerate(line):
        game.step(r * size + c)
        if i < 4:
            game.step(elsewhere[i][0] * size + elsewhere[i][1])
    assert_won_by_last_mover(game)
    with pytest.raises(ValueError, match="size: expected 5 to 19"):
        make_game("gomoku", size=3)


def test_go_captures_suicide_ko_and_scoring():
    # black captures a white stone in the corner
    game = play(make_game("go"), ["b1", "a1", "a2"])
    assert game.stones()[1].sum() == 0 and game.stones()[0].sum() == 2
    # white may not play where its stone would have no liberty (suicide)
    game = play(make_game("go"), ["b1", "j9", "a2"])
    assert not game.legal_mask()[game.parse_action("a1")]
    # ko: black takes at c2; white may not take back at once, but may after playing elsewhere twice
    game = play(make_game("go"), ["b3", "c3", "a2", "b2", "b1", "c1", "j9", "d2", "c2"])
    assert game.stones()[1, 9 - 2, 1] == 0 and not game.legal_mask()[game.parse_action("b2")]
    play(game, ["h8", "j8"])
    assert game.legal_mask()[game.parse_action("b2")]
    # area scoring with komi 7.5: two passes on an empty board give white the game
    game = play(make_game("go"), ["pass", "pass"])
    assert game.is_terminal() and game.to_play() == 0 and game.terminal_value() == -1.0  # black lost
    assert game.state.returns() == [-1.0, 1.0]


def test_go_pass_rule_not_losing_lets_the_agent_pass_only_while_the_count_does_not_lose():
    game = make_game("go", board_size=5, komi=7.5, pass_rule="not_losing")
    pass_ = game.pass_action

    def may_pass():
        acting, legal = game.acting_mask(), game.legal_mask()
        assert legal[pass_] and (acting[:pass_] == legal[:pass_]).all()  # only the pass is ever left out
        return bool(acting[pass_])

    assert not may_pass()                  # black to move on the empty board: behind by komi
    play(game, ["pass"])                   # the rules let it pass all the same
    assert may_pass()                      # white: ahead by komi
    play(game, ["c3"])                     # white's one stone reaches every empty point: 25 - 0 + 7.5 for white
    assert not may_pass()
    play(game, ["b2"])                     # a stone each, the empty points reach both: white ahead by komi
    assert may_pass()
    play(game, ["pass"])
    assert not may_pass()                  # black's pass now would end the game lost
    assert make_game("go", board_size=5).acting_mask()[pass_]  # the default: "always", as the rules
    with pytest.raises(ValueError, match="pass_rule: expected one of always, not_losing"):
        make_game("go", pass_rule="never")


@pytest.mark.parametrize("search", ["alphazero", "gumbel_alphazero"])
def test_an_agent_under_the_pass_rule_neither_passes_nor_trains_on_passing_while_behind(search):
    # 40 simulations over 26 moves: a search that offered the pass at its root would visit it
    config = load_config(CARTPOLE, [f"algorithm.search={search}", "algorithm.num_simulations=40",
                                    "algorithm.discount=1.0"])
    env = GameEnv("go", board_size=5, komi=7.5, pass_rule="not_losing")
    agent = make_agent(UniformModel(env.spec.num_actions), config, env.spec.action, np.random.default_rng(0))
    obs = EnvBatch([env], [0]).observe()
    assert not obs.legal[0, env.game().pass_action] and obs.legal[0, :-1].all()
    for temperature in (1.0, None):
        decision = agent.act(obs, temperature=temperature)
        assert decision.policy[0, env.game().pass_action] == 0 and decision.actions[0] != env.game().pass_action


def seki(komi: float, to_play: int = 0):
    """Two eyeless groups sharing the two liberties c4 and c5: whoever plays in one is captured at the other.
    Black plays 13 stones, white 10 and passes in between (never two passes in a row)."""
    game = make_game("go", board_size=5, komi=komi)
    black = [f"{c}{r}" for c in "ab" for r in range(1, 6)] + ["c1", "c2", "c3"]
    white = [f"{c}{r}" for c in "de" for r in range(1, 6)]
    for i, point in enumerate(black):
        game.step(game.parse_action(point))
        if i < 12 or to_play == 0:
            game.step(game.parse_action(white[i]) if i < len(white) else game.pass_action)
    assert game.to_play() == to_play and game.stones().sum(axis=(1, 2)).tolist() == [13, 10]
    return game


@pytest.mark.parametrize("mover", [0, 1])
def test_go_seki_the_first_to_fill_a_shared_liberty_is_captured(mover):
    game = seki(komi=0.5, to_play=mover)
    play(game, ["c5", "c4"])  # legal (not suicide), and the other side captures at once
    captured = game.stones().sum(axis=(1, 2))
    assert captured[mover] == 0 and captured[1 - mover] == [13, 10][1 - mover] + 1


@pytest.mark.parametrize("komi, black_wins", [(0.5, True), (2.5, True), (3.5, False)])
def test_go_seki_liberties_count_for_neither_side(komi, black_wins):
    # area: black 13 stones, white 10; c4 and c5 reach both colours, so neither's (black +3 - komi)
    game = play(seki(komi, to_play=1), ["pass", "pass"])
    assert game.is_terminal() and game.area_score() == pytest.approx(3.0 - komi)
    assert game.state.returns() == ([1.0, -1.0] if black_wins else [-1.0, 1.0])


def test_observations_are_seen_from_the_player_to_move():
    game = play(TicTacToe(), ["a3"])  # X at the top left, O to move
    obs = game.observation()
    assert obs.shape == (3, 3, 3)
    assert obs[1, 0, 0] == 1 and obs[0].sum() == 0 and (obs[2] == 1).all()  # the opponent's X; O to move
    play(game, ["c1"])
    obs = game.observation()
    assert obs[0, 0, 0] == 1 and obs[1, 2, 2] == 1 and (obs[2] == 0).all()
    go = play(make_game("go"), ["a1", "b1"])
    planes = go.observation()
    assert planes.shape == (17, 9, 9)
    assert planes[0, 8, 0] == 1 and planes[1, 8, 1] == 1      # now: own (black) a1, the opponent's b1
    assert planes[2, 8, 0] == 1 and planes[3].sum() == 0     # one move ago: black a1 only
    assert planes[4:16].sum() == 0 and (planes[16] == 0).all()  # before: the empty board; black to move


def test_moves_are_written_as_people_write_them():
    assert [TicTacToe().action_name(a) for a in (0, 4, 8)] == ["a3", "b2", "c1"]
    assert make_game("connect_four").action_name(0) == "1"
    go = make_game("go")
    assert go.action_name(0) == "a1" and go.action_name(8) == "j1" and go.action_name(81) == "pass"
    assert go.parse_action("J9") == 80 and go.parse_action(" Pass ") == 81
    with pytest.raises(ValueError, match="'i1' is not a move of Go"):
        go.parse_action("i1")


def test_a_game_env_takes_its_parameters_from_env_kwargs():
    env = GameEnv("gomoku", size=6)
    assert env.spec.obs_shape == (3, 6, 6) and env.spec.num_actions == 36 and env.spec.num_players == 2
    with pytest.raises(EnvError, match="env.kwargs for 'gomoku'"):
        GameEnv("gomoku", width=6)
    with pytest.raises(EnvError, match="size: expected 5 to 19"):
        GameEnv("gomoku", size=40)


def test_the_lookahead_player_wins_when_it_can_and_blocks_when_it_must():
    rng = np.random.default_rng(0)
    lookahead = LookaheadPlayer()
    win_or_block = TicTacToe.from_string("xx.oo....")  # X to move: c3 wins (and would block too)
    assert lookahead(win_or_block, rng) == 2
    block = TicTacToe.from_string("xx..o....")         # O to move: only c3 stops X
    assert all(lookahead(block, rng) == 2 for _ in range(10))
    game = play(make_game("connect_four"), ["1", "7", "2", "7", "3"])  # O must block at 4
    assert lookahead(game, rng) == game.parse_action("4")


def test_the_perfect_player_knows_tictactoe_is_a_draw_and_never_loses_to_random():
    perfect = PerfectPlayer()
    assert perfect.value(TicTacToe()) == 0.0
    assert perfect.value(TicTacToe.from_string("xx.oo....")) == 1.0
    rng = np.random.default_rng(1)
    random = make_opponent("random")
    for i in range(40):
        game = TicTacToe()
        players = [perfect, random] if i % 2 == 0 else [random, perfect]
        while not game.is_terminal():
            game.step(players[game.to_play()](game, rng))
        perfect_to_move = game.to_play() == i % 2
        assert (game.terminal_value() if perfect_to_move else -game.terminal_value()) >= 0


def test_the_mcts_player_plays_legal_moves_and_finds_a_win():
    mcts = make_opponent("mcts", simulations=200, seed=0)
    game = play(make_game("connect_four"), ["1", "7", "2", "7", "3", "7"])  # X to move: 4 wins
    assert mcts(game, np.random.default_rng(0)) == game.parse_action("4")
    with pytest.raises(ValueError, match="unknown opponent 'stockfish'"):
        make_opponent("stockfish")


def test_a_match_plays_half_the_games_as_each_side_and_counts_from_the_agents_view():
    config = load_config(CARTPOLE, ["algorithm.search=alphazero", "algorithm.num_simulations=200",
                                    "algorithm.discount=1.0"])
    agent = make_agent(UniformModel(), config, GameEnv("tictactoe").spec.action, np.random.default_rng(0))
    progress = []
    results = play_match(EnvConfig(id="tictactoe"), agent, make_opponent("random"), 20, seed=0,
                         progress=lambda finished, games: progress.append((finished, games)))
    assert [p for p, _ in results] == [0, 1] * 10
    finished = [f for f, games in progress if games == 20]
    assert len(finished) == len(progress) >= 5 and finished[0] == 0 and finished == sorted(finished)
    assert 0 < finished[-1] < 20  # games end after 5 to 9 moves; it is called before each turn
    outcomes = np.array([o for _, o in results])
    assert set(outcomes) <= {-1.0, 0.0, 1.0} and (outcomes == 1).mean() > 0.6  # 200 rule-based simulations
    metrics = match_metrics(results)
    assert metrics["eval_return_mean"] == pytest.approx(outcomes.mean())
    assert metrics["eval_first_win_rate"] == pytest.approx((outcomes[::2] == 1).mean())
    assert metrics["eval_second_loss_rate"] == pytest.approx((outcomes[1::2] == -1).mean())
    assert metrics["eval_win_rate"] + metrics["eval_draw_rate"] + metrics["eval_loss_rate"] == pytest.approx(1.0)


def test_a_match_plays_in_rounds_of_num_envs_games_keeping_each_games_side():
    config = load_config(CARTPOLE, ["algorithm.search=alphazero", "algorithm.num_simulations=20",
                                    "algorithm.discount=1.0"])
    agent = make_agent(UniformModel(), config, GameEnv("tictactoe").spec.action, np.random.default_rng(0))
    searched = []  # the number of games in each of the agent's batched searches

    class Counting:
        def act(self, observed, temperature):
            searched.append(len(observed.to_play))
            return agent.act(observed, temperature=temperature)

    progress = []
    results = play_match(EnvConfig(id="tictactoe"), Counting(), make_opponent("random"), 7, seed=0,
                         progress=lambda finished, games: progress.append((finished, games)), num_envs=3)
    assert [p for p, _ in results] == [0, 1, 0, 1, 0, 1, 0]
    assert max(searched) <= 3 and len(results) == 7
    finished = [f for f, games in progress]
    assert finished == sorted(finished) and finished[0] == 0 and 6 <= finished[-1] < 7
    assert {games for _, games in progress} == {7}
    with pytest.raises(ValueError, match="num_envs"):
        play_match(EnvConfig(id="tictactoe"), agent, make_opponent("random"), 2, seed=0, num_envs=0)


def test_match_metrics_by_hand():
    metrics = match_metrics([(0, 1.0), (1, -1.0), (0, 0.0), (1, 1.0)])
    assert metrics["eval_return_mean"] == 0.25 and metrics["eval_episodes"] == 4
    assert metrics["eval_first_win_rate"] == 0.5 and metrics["eval_first_draw_rate"] == 0.5
    assert metrics["eval_second_win_rate"] == 0.5 and metrics["eval_second_loss_rate"] == 0.5
    assert metrics["eval_loss_rate"] == 0.25


@pytest.mark.parametrize("search", ["alphazero", "gumbel_alphazero", "sampled_alphazero"])
def test_the_rule_based_searches_take_a_win_in_one_and_train_on_their_policy(search):
    config = load_config(CARTPOLE, [f"algorithm.search={search}", "algorithm.num_simulations=16",
                                    "algorithm.discount=1.0", "algorithm.num_sampled_actions=5"])
    env = GameEnv("tictactoe")
    agent = make_agent(UniformModel(), config, env.spec.action, np.random.default_rng(0))
    batch = EnvBatch([env], [0])
    for move in ("a3", "a2", "b3", "b2"):  # X on a3 and b3, O on a2 and b2: X wins at c3
        batch.step(np.array([env.game().parse_action(move)]))
    legal = env.game().legal_mask()
    for _ in range(5 if search == "sampled_alphazero" else 1):  # c3 must be among the 5 actions sampled
        decision = agent.act(batch.observe(), temperature=None)
        if search != "sampled_alphazero" or 2 in decision.sampled_actions[0]:
            break
    assert env.game().action_name(int(decision.actions[0])) == "c3"
    assert decision.policy[0].sum() == pytest.approx(1.0)
    if search == "sampled_alphazero":  # the policy is over the K sampled actions, all of them legal
        slots = decision.policy[0] > 0
        assert legal[decision.sampled_actions[0][slots]].all()
        assert decision.sampled_actions[0][decision.policy[0].argmax()] == 2
    else:
        assert decision.policy[0].argmax() == 2
        exploring = agent.act(batch.observe(), temperature=1.0)
        assert exploring.policy[0][~legal].sum() == 0


def test_go_area_scores_agree_with_the_rules_winner_of_finished_games():
    rng = np.random.default_rng(0)
    finished = 0
    for _ in range(60):
        game = make_game("go", board_size=7, komi=7.5)
        while not game.is_terminal():
            moves = np.flatnonzero(game.legal_mask()[:-1])
            game.step(int(rng.choice(moves)) if moves.size and rng.random() < 0.97 else game.pass_action)
        if game.moves[-2:] == (game.pass_action, game.pass_action):  # (OpenSpiel ends a repetition as a draw)
            finished += 1
            assert np.sign(game.area_score()) == game.state.returns()[0], game.render()
    assert finished >= 15  # random play on 7x7 repeats a position in about half the games


def test_elo_ratings_by_hand():
    from zenzero.acting.rating import expected_score, ladder_ratings, rate

    assert expected_score(200.0, 0.0) == pytest.approx(1 / (1 + 10 ** -0.5))
    # 76 wins in 100 games, plus the virtual draw: 101 E(r) = 76.5, r = 400 log10(E / (1 - E))
    e = 76.5 / 101
    assert rate([(0.0, 1.0)] * 76 + [(0.0, 0.0)] * 24) == pytest.approx(400 * np.log10(e / (1 - e)), abs=1e-6)
    assert rate([(300.0, 0.5)] * 8) == pytest.approx(300.0, abs=1e-6)
    assert 0 < rate([(0.0, 1.0)] * 10) < 1000  # all won: finite
    ratings = ladder_ratings(3, {(0, 1): [0.0] * 76 + [1.0] * 24, (1, 2): [0.0] * 76 + [1.0] * 24})
    assert ratings[0] == 0 and ratings[1] == pytest.approx(ratings[2] - ratings[1], abs=1.0)
    assert ratings[1] == pytest.approx(400 * np.log10(e / (1 - e)), abs=3.0)


def test_a_ladder_rates_its_members_in_order_and_the_agent_on_their_scale():
    from zenzero.acting.evaluation import Ladder

    ladder = Ladder(EnvConfig(id="tictactoe"), ["random", "lookahead", "perfect"], games=20, seed=0)
    assert ladder.ratings[0] == 0 and ladder.ratings[0] < ladder.ratings[1] < ladder.ratings[2]
    config = load_config(CARTPOLE, ["algorithm.search=alphazero", "algorithm.num_simulations=300",
                                    "algorithm.discount=1.0"])
    agent = make_agent(UniformModel(), config, GameEnv("tictactoe").spec.action, np.random.default_rng(0))
    rated = ladder.rate(agent)
    assert set(rated) == {"eval_elo", "eval_score_vs_random", "eval_score_vs_lookahead", "eval_score_vs_perfect"}
    assert rated["eval_score_vs_random"] > rated["eval_score_vs_perfect"]
    assert ladder.ratings[0] < rated["eval_elo"] < ladder.ratings[2] + 400


def test_go_refuses_exactly_the_moves_that_would_repeat_an_earlier_board():
    """Positional superko. OpenSpiel plays such a move and ends the game as a draw; the wrapper's legal
    moves leave out exactly those, over random games on a small board (where boards repeat often)."""
    rng = np.random.default_rng(0)
    refused = 0
    for _ in range(60):
        game = make_game("go", board_size=5, komi=0.5)
        while not game.is_terminal():
            ours, theirs = game.legal_mask(), np.asarray(game.state.legal_actions_mask(), bool)
            assert not (ours & ~theirs).any()
            for point in np.flatnonzero(theirs):
                child = game.state.clone()
                child.apply_action(int(point))
                repeats = child.is_terminal() and child.returns() == [0.0, 0.0] and point != game.pass_action
                assert ours[point] != repeats, (game.render(), game.action_name(point))
                refused += repeats
            moves = np.flatnonzero(ours[:-1])
            game.step(int(rng.choice(moves)) if moves.size and rng.random() < 0.97 else game.pass_action)
        assert game.state.returns() != [0.0, 0.0]  # no game ends in a repetition
    assert refused >= 3


def test_nim_is_lost_by_the_player_to_move_on_a_multiple_of_max_take_plus_one():
    perfect = PerfectPlayer()
    for pile in range(1, 14):
        assert perfect.value(make_game("nim", pile=pile)) == (-1.0 if pile % 4 == 0 else 1.0), pile
        assert perfect.value(make_game("nim", pile=pile, max_take=2)) == (-1.0 if pile % 3 == 0 else 1.0), pile
    game = play(make_game("nim", pile=5), ["2", "1"])  # 2 left: taking 3 is not a move
    assert game.legal_mask().tolist() == [True, True, False] and game.to_play() == 0
    with pytest.raises(ValueError, match="not legal with 2 stones left"):
        game.step(2)
    game.step(game.parse_action("2"))
    assert_won_by_last_mover(game)
    assert game.outcome(0) == 1.0 and game.outcome(1) == -1.0
    env = GameEnv("nim", pile=2)
    first = env.reset()
    assert first.obs.tolist() == [0.0, 0.0, 1.0] and first.legal.tolist() == [True, True, False]
    last = env.step(np.array(1))  # the mover takes the last two stones: its reward is the win
    assert last.terminated and last.reward == 1.0
    with pytest.raises(ValueError, match="mcts opponent runs OpenSpiel's bot, which cannot play Nim"):
        make_opponent("mcts")(make_game("nim"), np.random.default_rng(0))
