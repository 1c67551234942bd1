"""The spellings of the device and precision settings, without torch: the command line's help and
argument checks read them before anything heavy is loaded (:mod:`dgnav.devices` resolves them)."""

DEVICE_HELP = "auto (CUDA when present), cpu, cuda or cuda:N"
DEVICE_PATTERN = r"^(auto|cpu|cuda(:\d+)?)$"
PRECISIONS = ("fp32", "bf16")
