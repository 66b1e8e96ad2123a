"""Where Dr.Jit (Mitsuba's llvm_* variants) finds libLLVM, on any machine.

DRJIT_LIBLLVM_PATH when set; else the system's libLLVM of the wanted major
version as the dynamic linker lists it (`ldconfig -p`); else the library in
`llvm-config-N --libdir`. bench/peers/install.sh installs Debian's libllvm19.
"""
import glob
import os
import re
import shutil
import subprocess


def libllvm_path(version=19):
    """The path of libLLVM `version`, or None (also when DRJIT_LIBLLVM_PATH names a missing file)."""
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env:
        return env if os.path.exists(env) else None
    ldconfig = shutil.which("ldconfig") or shutil.which("ldconfig", path="/sbin:/usr/sbin")
    listing = ""
    if ldconfig:
        listing = subprocess.run([ldconfig, "-p"], capture_output=True, text=True).stdout
    pat = re.compile(r"^\s*(libLLVM[-.]%d\S*|libLLVM\.so\.%d\S*) .*=> (\S+)$" % (version, version))
    for line in listing.splitlines():
        m = pat.match(line)
        if m and os.path.exists(m.group(2)):
            return m.group(2)
    config = shutil.which(f"llvm-config-{version}")
    if config:
        libdir = subprocess.run([config, "--libdir"], capture_output=True, text=True).stdout.strip()
        for p in sorted(glob.glob(os.path.join(libdir, "libLLVM*.so*"))):
            return p
    return None
