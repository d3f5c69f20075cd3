# snake experiment af-vs-mpf: Remark 1, AF vs MPF response to contact pulses (section 7).
af-vs-mpf:
  seed: 0                  # seed of the pulse train
  sides: [e, f, both]      # contact side of the pulses
  c: null                  # free-response input c; null = Table I
  duration: 60.0           # simulated time [s]
  quick:
    duration: 25.0         # two pulses
