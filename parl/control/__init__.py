"""Control-side building blocks shared by simulation and a real-robot runtime.

``apf``        the artificial potential field (paper Sec. "Artifical Potential Field")
               and the action decoder that maps a normalized policy action to its parameters.
``reference``  the bounded reference generator (paper Sec. "Motion Planning and Control").

Both modules are pure numpy so they can run inside a 100 Hz loop without torch or MuJoCo.
"""
