"""The record every reader returns (:class:`~encspeed_cli.capture.records.Capture`) and
its lazy columns."""
