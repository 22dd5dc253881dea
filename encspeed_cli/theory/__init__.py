"""What the estimators can do on paper: their error bounds, and whether a measured error
is over its bound."""
