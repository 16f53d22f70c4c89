"""`uncertain-crowd reproduce`: the paper's section V as one command, its fixed protocol and its
report."""
