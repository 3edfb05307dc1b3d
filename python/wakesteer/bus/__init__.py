"""The LCM client layer: the one protocol client of the simulator and the controller (protocol),
the messages read without the generated decoders (wire), the processes and their private LCM URL
(simbus, netns), logs (lcmlog) and the processes' CPU and memory (procstat)."""
