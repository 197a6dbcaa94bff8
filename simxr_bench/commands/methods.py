"""``simxr-bench train METHOD`` and ``eval METHOD``: one generic command per registered
method (:mod:`simxr_bench.policies.registry`), its options made from the option
dataclasses of its entries and of the method (:mod:`.options`), beside the commands
that are no method (``train imitator``, ``train encoder``, ``eval imitator``)."""

from __future__ import annotations

import click
from click.core import ParameterSource
from tqdm import tqdm

from ..discovery import resolve
from ..policies.options import OptionConflict
from ..policies.registry import MethodSpec, methods
from .lazy import LazyCommands
from .options import click_options, from_options


class MethodGroup(LazyCommands, click.Group):
    """A group of ``lazy`` commands (name -> ("module:attribute", first paragraph)) and one
    command per registered method, made by ``make(spec)`` from its ``help_of(spec)``."""

    def __init__(self, *args, lazy: dict[str, tuple[str, str]], make, help_of, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy, self.make, self.help_of = lazy, make, help_of

    def more_commands(self) -> dict[str, tuple[object, str]]:
        return {
            spec.cli_name: ((lambda spec=spec: self.make(spec)), self.help_of(spec).split("\n\n")[0])
            for spec in methods().values()
        }


def _given(ctx: click.Context, values: dict) -> frozenset[str]:
    return frozenset(n for n in values if ctx.get_parameter_source(n) is not ParameterSource.DEFAULT)


class EntryCommand(click.Command):
    """A method's ``train``/``eval`` command. Its entry (``target``, ``"module:attribute"``),
    and with it the shared options, is imported when the command runs or shows its own
    help, not when its group lists it; ``own``: the method's option dataclass; ``run(result,
    values)`` shows what the entry returned."""

    def __init__(self, spec: MethodSpec, target, own: type | None, help_text: str, run):
        super().__init__(spec.cli_name, callback=self._call, help=help_text)
        self.spec, self.target, self.own, self.show = spec, target, own, run
        self.entry = None

    def _load(self):
        if self.entry is None:
            self.entry = resolve(self.target)
            name = self.spec.cli_name
            self.params = click_options(self.entry.options, name) + click_options(self.own, name)
            self.help = self.help.replace("{entry}", getattr(self.entry, "help", "")).replace("\n\n\n", "\n\n")
        return self.entry

    def get_params(self, ctx: click.Context) -> list[click.Parameter]:
        self._load()
        return super().get_params(ctx)

    def _call(self, **values) -> None:
        entry, ctx = self._load(), click.get_current_context()
        shared, own = from_options(entry.options, values), from_options(self.own, values)
        try:
            self.show(entry(self.spec, shared, own, _given(ctx, values)), values)
        except OptionConflict as exc:
            raise click.UsageError(str(exc)) from None


def _run_training(job, values: dict) -> None:
    click.echo(job.banner)
    bar = tqdm(total=job.total, initial=job.initial, desc=job.desc, unit=job.unit, disable=values["quiet"])

    def show(log: dict) -> None:
        bar.set_postfix(**job.postfix(log))
        bar.update()

    summary = job.run(show, values["max_minutes"])
    bar.close()
    click.echo(summary)


def _print_evaluation(evaluation, values: dict) -> None:
    click.echo(evaluation.text)
    if values["out"]:
        evaluation.save(values["out"])
        click.echo(f"wrote {values['out']}")


def train_command(spec: MethodSpec) -> click.Command:
    """``train <method>``: the spec's training entry under a progress bar."""
    return EntryCommand(spec, spec.trainer, spec.train_options, spec.train_help, _run_training)


def eval_command(spec: MethodSpec) -> click.Command:
    """``eval <method>``: the spec's evaluation entry, printed and, with ``--out``, saved."""
    return EntryCommand(spec, spec.evaluator, spec.eval_options, spec.eval_help, _print_evaluation)


train_group = MethodGroup(
    "train",
    help="Train imitators and methods.",
    lazy={
        "imitator": (
            "simxr_bench.commands.imitator:train_imitator_command",
            (
                "Train an imitator on a motion library's sequences (PHC's observation and reward, early termination "
                "when a body is 0.25 m from its reference, seeded)."
            ),
        ),
        "encoder": (
            "simxr_bench.commands.encoder:train_encoder_command",
            (
                "Pretrain the students' image encoder: regress the 24 headset-frame joints (what UnrealEgo predicts) "
                "from the training split's images, with the students' backbone and a linear head."
            ),
        ),
    },
    make=train_command,
    help_of=lambda spec: spec.train_help,
)

eval_group = MethodGroup(
    "eval",
    help="Evaluate imitators and methods.",
    lazy={
        "imitator": (
            "simxr_bench.commands.imitator:eval_imitator_command",
            (
                "Imitation table: Succ, G-MPJPE, MPJPE, PA-MPJPE, acc, vel, residual force; over all sequences and, "
                "where some cannot be followed on a flat floor, over the feasible ones."
            ),
        ),
    },
    make=eval_command,
    help_of=lambda spec: spec.eval_help,
)
