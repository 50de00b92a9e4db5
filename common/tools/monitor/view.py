"""The rendering of a snapshot of `zenzero monitor` (rich tables: topics, members, training)."""

from __future__ import annotations

import time

from zenzero.tools.monitor.snapshot import Snapshot


def _num(value, spec: str = ",.1f") -> str:
    return "-" if value is None else format(value, spec)


def _megabytes(value: float | None) -> str:
    if value is None:
        return "-"
    return "<0.001" if 0 < value < 0.001 else f"{value:.3f}"


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    if seconds < 120:
        return f"{seconds:.1f} s"
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s"


def render(snap: Snapshot):
    """Returns the rich renderable of a snapshot: topics, members and training tables."""
    from rich.console import Group
    from rich.table import Table

    head = (f"[bold]zenzero run {snap.run}[/] · {time.strftime('%H:%M:%S', time.localtime(snap.time))} · "
            f"listening {_duration(snap.listened_s)} · rates over {snap.window_s:g} s")
    topic_table = Table(title="topics", title_justify="left", expand=False)
    topic_table.add_column("topic", no_wrap=True)
    for name, justify in (("kind", "left"), ("msg/s", "right"), ("MB/s", "right"), ("last", "right"),
                          ("replies/s", "right"), ("note", "left")):
        topic_table.add_column(name, justify=justify)
    notes = []
    for row in snap.topics:
        if row.kind == "query":
            notes.append(f"{row.topic}: {row.source}")
            note = f"see [{len(notes)}]"
        else:
            note = f"{row.keys} key{'s' if row.keys != 1 else ''}"
        topic_table.add_row(row.topic, row.kind, _num(row.messages_per_s), _megabytes(row.mb_per_s),
                            _duration(row.last_s), _num(row.replies_per_s), note,
                            style=None if row.messages_per_s else "dim")
    caption = [f"[{i}] {note}" for i, note in enumerate(notes, 1)]
    if snap.silent_topics:
        caption.append(f"no traffic seen on: {', '.join(snap.silent_topics)}")
    topic_table.caption, topic_table.caption_justify = "\n".join(caption), "left"
    member_table = Table(title=f"members ({len(snap.members)})", title_justify="left")
    for name in ("role", "id", "host", "uptime"):
        member_table.add_column(name)
    for m in snap.members:
        member_table.add_row(m.service, m.id, m.host or "-", _duration(m.uptime_s))
    return Group(head, topic_table, member_table, _training_table(snap))


def _training_table(snap: Snapshot):
    from rich.table import Table

    table = Table(title="training", title_justify="left", show_header=False)
    table.add_column("what", style="bold")
    table.add_column("value")
    lim = snap.limiter
    if lim is None:
        table.add_row("limiter", "-")
    else:
        state = f"inserts {'open' if lim.insert_open else '[red]closed[/]'}, samples " + \
                ("open" if lim.sample_open else "[red]closed[/]")
        target = f"target {lim.replay_ratio:g}" if lim.replay_ratio else "no limit"
        table.add_row("limiter", f"replay ratio {lim.ratio:.2f} ({target}) · {state} · "
                                 f"replay {lim.size:,} · inserts {lim.inserts:,} · samples {lim.samples:,}")
    learner = snap.learner
    if learner is None:
        table.add_row("learner", "-")
    else:
        losses = " · ".join(f"{k} {v:.4f}" for k, v in learner.losses.items())
        table.add_row("learner", f"step {learner.learner_step:,} · {_num(learner.steps_per_s, '.2f')} steps/s · "
                                 f"weights v{_num(learner.weights_version, 'd')}" + (f"\n{losses}" if losses else ""))
    for c in snap.collectors:
        table.add_row(f"collector {c.id}", f"{c.env_steps:,} env steps · {_num(c.env_steps_per_s)} /s · "
                                           f"weights v{_num(c.model_version, 'd')}")
    total = sum(c.env_steps for c in snap.collectors)
    table.add_row("collectors", f"{len(snap.collectors)} · {total:,} env steps · {_num(snap.env_steps_per_s)} /s")
    ev = snap.evaluator
    table.add_row("eval", "-" if ev is None else
                  f"return {ev.return_mean:.1f} ± {_num(ev.return_std)} over {_num(ev.episodes, 'd')} episodes · "
                  f"weights v{_num(ev.model_version, 'd')} (learner step {_num(ev.learner_step, ',d')}) · "
                  f"{_duration(ev.age_s)} ago"
                  + "".join(f" · {side} {value:.1f}" for side, value in ev.sides))
    if snap.restarts:
        table.add_row("restarts", " · ".join(f"{name} {n}" for name, n in snap.restarts.items()))
    if snap.acl_denied is not None:
        table.add_row("denied", f"{snap.acl_denied:,} messages dropped by the router's access control")
    return table
