# All hands estimated in one depth image.
Header header                        # the depth image's stamp and frame
HandOrientation[] hands
float64 latency_ms                   # image received -> results ready, in this process
