"""The limit of balance: the recoverable set computed independently of every
controller (docs/method.md §13)."""
