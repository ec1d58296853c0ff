"""`teachbot demo`: a narrated teaching of Lay out Table from the bundled transcript."""

from __future__ import annotations


def run(args) -> int:
    from rich.console import Console

    from teachbot.app import DEMO_TRANSCRIPT, make_replayer
    from teachbot.errors import TeachbotError

    if not DEMO_TRANSCRIPT.is_file():
        raise TeachbotError(f"the demo transcript {DEMO_TRANSCRIPT} is missing; reinstall with 'pip install -e .'.")
    from teachbot.hardware.audio import make_speaker

    console = Console()
    speaker, note = make_speaker(text_only=args.text_only)
    if note and not args.text_only:
        console.print(f"[dim]{note}[/dim]")

    def narrate(kind, payload):
        if kind == "T":
            console.print(f"[bold cyan]teacher:[/bold cyan] {payload}", highlight=False)
        elif kind == "said":
            for line in payload:
                console.print(f"[bold green]robot:[/bold green] {line}", highlight=False)
                speaker.speak(line)
                speaker.wait()
        else:
            for line in payload.utterances:
                console.print(f"[bold green]robot:[/bold green] {line}", highlight=False)
                speaker.speak(line)
                speaker.wait()
            for renderable in payload.displays:
                console.print(renderable)

    console.print("[dim]A narrated teaching of 'lay out table' (the reference's training video, as a program).[/dim]")
    outcome = make_replayer(observer=narrate).run(DEMO_TRANSCRIPT)
    if not outcome.passed:
        console.print(f"[red]The demo went differently than expected: {outcome.summary()}[/red]")
        return 1
    console.print("[dim]End of the demo: every step shown worked.[/dim]")
    return 0
