"""Control-side building blocks shared by simulation and a real-robot runtime.

``apf``        the artificial potential field (paper Sec. "Artifical Potential Field")
               and the action decoder that maps a normalized policy action to its parameters.
``reference``  the bounded reference generator (paper Sec. "Motion Planning and Control").
``damping``    the impedance law's damping rule D = 2 zeta sqrt(K m_eff).

These modules are numpy (numba-compiled where a loop needs it), so they can run inside a 100 Hz
loop without torch or MuJoCo.
"""
