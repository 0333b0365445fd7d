set terminal pngcairo size 1000,800 font 'Sans,10' noenhanced
set output 'data/example/table3.solve_residuals.png'
set datafile separator ','
set key top right
set grid
set ylabel 'residual [um]'
set multiplot layout 2,1 title 'data set table3-seed1-variant0-nst1: centroid residuals of lsq_iterated (measured - predicted)'
set xlabel 'image (in time order)'
plot 'data/example/table3.solve_residuals.csv' every ::1 using 1:5 with points pt 7 ps 0.5 lc rgb '#b00000' title 'x', \
     '' every ::1 using 1:6 with points pt 7 ps 0.5 lc rgb '#0040b0' title 'y', \
     '' every ::1 using 1:($9 > 0 ? $5 : 1/0) with points pt 6 ps 2 lc rgb 'black' title 'outlier', \
     '' every ::1 using 1:($9 > 0 ? $6 : 1/0) with points pt 6 ps 2 lc rgb 'black' notitle
set xlabel 'marker id'
plot 'data/example/table3.solve_residuals.csv' every ::1 using 3:5 with points pt 7 ps 0.5 lc rgb '#b00000' title 'x', \
     '' every ::1 using 3:6 with points pt 7 ps 0.5 lc rgb '#0040b0' title 'y', \
     '' every ::1 using 3:($9 > 0 ? $5 : 1/0) with points pt 6 ps 2 lc rgb 'black' title 'outlier', \
     '' every ::1 using 3:($9 > 0 ? $6 : 1/0) with points pt 6 ps 2 lc rgb 'black' notitle
unset multiplot
