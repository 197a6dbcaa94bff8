"""``simxr-bench report``: the paper's tables and plots from saved evaluation files."""
