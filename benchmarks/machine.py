"""What the benchmarks' JSON records of the machine that measured them."""
import platform


def cpu_name():
    """The CPU's model name as /proc/cpuinfo gives it (platform.processor() where it has none)."""
    with open('/proc/cpuinfo') as handle:
        return next((line.split(':', 1)[1].strip() for line in handle
                     if line.startswith('model name')), platform.processor())
