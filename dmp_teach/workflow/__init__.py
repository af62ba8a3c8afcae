"""The teaching workflow: the paper's flow as a transitions state machine, and the session."""
