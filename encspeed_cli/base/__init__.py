"""What every stage shares: units and ranges of the numbers a user gives, the modes, the
one place an output file is opened, the fast-path switch and forked helpers."""
