"""The ground floor: what every layer may use and that uses no other layer.

* :mod:`~ltsmc.util.validation`: :class:`ParameterError` and the checks that name the
  key and the allowed range;
* :mod:`~ltsmc.util.libm`, :mod:`~ltsmc.util.trig`: the C library's ``pow`` and the
  trigonometry both engines share, to the last bit;
* :mod:`~ltsmc.util.kernelcache`: where compiled code is cached, and its key;
* :mod:`~ltsmc.util.codeversion`: the hash of the code a stored result was made with.
"""
