"""The uncertainty predictor's programs: collecting scans, the dataset of windows, its training and
its evaluation."""
