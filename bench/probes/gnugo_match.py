"""A Go checkpoint against GNU Go over the Go Text Protocol: N games, colours alternating.

    python bench/probes/gnugo_match.py CHECKPOINT [--games 20] [--level 1] [--gnugo /usr/games/gnugo]
                                       [--simulations N] [--komi 7.5] [--max-moves 324]

Starts `zenzero gtp CHECKPOINT` and `gnugo --mode gtp --level L` (Debian's `gnugo` package), and for each
game sends `boardsize`, `clear_board` and `komi` to both, then asks the side to move for `genmove` and plays
its answer on the other, until both pass in a row (or a side resigns, or `--max-moves`). The result is GNU
Go's `final_score` (area scoring with the komi, after removing the stones GNU Go judges dead); zenzero's own
`final_score` is printed beside it (area scoring that counts every stone on the board alive, as the rules
the agent trains on: the two differ while dead stones are left on the board). Prints each game and the
agent's wins as black, as white and overall.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path


class GtpProcess:
    """A GTP engine as a subprocess: `ask(command)` returns its answer, raising on a '?' answer."""

    def __init__(self, name: str, args: list[str]):
        self.name = name
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def ask(self, command: str) -> str:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        lines = []
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError(f"{self.name} ended while answering {command!r}")
            if line.strip() == "" and lines:
                break
            if line.strip():
                lines.append(line.rstrip("\n"))
        answer = "\n".join(lines)
        if answer.startswith("?"):
            raise RuntimeError(f"{self.name} refused {command!r}: {answer}")
        return answer.lstrip("=").strip()

    def close(self) -> None:
        try:
            self.ask("quit")
        except (RuntimeError, BrokenPipeError):
            pass
        self.proc.wait(timeout=10)


def play_game(black: GtpProcess, white: GtpProcess, max_moves: int) -> tuple[str, int]:
    """Plays one game; returns (how it ended, moves played)."""
    players = {"b": black, "w": white}
    colour, passes = "b", 0
    for move in range(max_moves):
        vertex = players[colour].ask(f"genmove {colour}")
        if vertex.lower() == "resign":
            return f"{colour} resigned", move
        other = "w" if colour == "b" else "b"
        players[other].ask(f"play {colour} {vertex}")
        passes = passes + 1 if vertex.lower() == "pass" else 0
        if passes == 2:
            return "two passes", move + 1
        colour = other
    return "move limit", max_moves


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--games", type=int, default=20)
    parser.add_argument("--level", type=int, default=1)
    parser.add_argument("--gnugo", default=shutil.which("gnugo") or "/usr/games/gnugo")
    parser.add_argument("--simulations", type=int, default=0)
    parser.add_argument("--komi", type=float, default=7.5)
    parser.add_argument("--max-moves", type=int, default=324)
    args = parser.parse_args()
    if not Path(args.gnugo).exists():
        print(f"no GNU Go at {args.gnugo}: apt-get install gnugo, or --gnugo PATH", file=sys.stderr)
        return 2
    agent = GtpProcess("zenzero", [sys.executable, "-m", "zenzero.cli", "gtp", str(args.checkpoint),
                                   "--simulations", str(args.simulations)])
    gnugo = GtpProcess("gnugo", [args.gnugo, "--mode", "gtp", "--level", str(args.level)])
    wins = {"b": 0, "w": 0}
    try:
        for engine in (agent, gnugo):
            engine.ask("boardsize 9")
        for game in range(args.games):
            agent_colour = "b" if game % 2 == 0 else "w"
            for engine in (agent, gnugo):
                engine.ask("clear_board")
                engine.ask(f"komi {args.komi}")
            black, white = (agent, gnugo) if agent_colour == "b" else (gnugo, agent)
            ended, moves = play_game(black, white, args.max_moves)
            if "resigned" in ended:
                winner = "w" if ended.startswith("b") else "b"
                score, ours = f"{winner.upper()}+R", "-"
            else:
                score, ours = gnugo.ask("final_score"), agent.ask("final_score")
                winner = score[0].lower() if score[0] in "BW" else "draw"
            if winner == agent_colour:
                wins[agent_colour] += 1
            print(f"game {game + 1}: agent {'black' if agent_colour == 'b' else 'white'}, {ended} after {moves} "
                  f"moves, GNU Go scores {score} (zenzero {ours}): agent {'won' if winner == agent_colour else 'lost'}",
                  flush=True)
    finally:
        agent.close()
        gnugo.close()
    per_side = (args.games + 1) // 2, args.games // 2
    print(f"agent against GNU Go level {args.level}: won {wins['b'] + wins['w']} of {args.games} "
          f"({wins['b']} of {per_side[0]} as black, {wins['w']} of {per_side[1]} as white)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
